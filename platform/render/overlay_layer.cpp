// The overlay as a texture on a quad; GLES2 state that the avatar renderer sets again each
// frame (depth test, culling, attribute arrays) is switched here for the overlay only.
#include "render/overlay_layer.hpp"

#include <GLES2/gl2.h>

#include <string>

#include "render/gl_util.hpp"

namespace eriface {
namespace {

const char* kVs = R"(attribute vec2 aPos;
varying vec2 vUv;
void main() {
  vUv = vec2(aPos.x * 0.5 + 0.5, 0.5 - aPos.y * 0.5);  // row 0 of the picture at the top
  gl_Position = vec4(aPos, 0.0, 1.0);
})";
const char* kFs = R"(precision mediump float;
varying vec2 vUv;
uniform sampler2D uTex;
void main() { gl_FragColor = texture2D(uTex, vUv); })";

}  // namespace

OverlayLayer::OverlayLayer(int width, int height) : w_(width), h_(height) {
  program_ = buildGlProgram(kVs, kFs, "overlay");
  aPos_ = glGetAttribLocation(program_, "aPos");
  uTex_ = glGetUniformLocation(program_, "uTex");
  const float quad[] = {-1, -1, 1, -1, -1, 1, 1, 1};
  glGenBuffers(1, &vbo_);
  glBindBuffer(GL_ARRAY_BUFFER, vbo_);
  glBufferData(GL_ARRAY_BUFFER, sizeof quad, quad, GL_STATIC_DRAW);
  glGenTextures(1, &tex_);
  glBindTexture(GL_TEXTURE_2D, tex_);
  // Nearest: each texel covers whole framebuffer pixels, so text stays sharp when supersampled.
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA, w_, h_, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
}

OverlayLayer::~OverlayLayer() {
  if (tex_) glDeleteTextures(1, &tex_);
  if (vbo_) glDeleteBuffers(1, &vbo_);
  if (program_) glDeleteProgram(program_);
}

void OverlayLayer::draw(const uint8_t* rgba, int fbW, int fbH, bool changed) {
  glViewport(0, 0, fbW, fbH);
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_CULL_FACE);
  glEnable(GL_BLEND);
  glBlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, tex_);
  if (changed || !uploaded_) {
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, w_, h_, GL_RGBA, GL_UNSIGNED_BYTE, rgba);
    uploaded_ = true;
  }
  glUseProgram(program_);
  glUniform1i(uTex_, 0);
  for (GLuint a = 0; a < 8; ++a) glDisableVertexAttribArray(a);
  glBindBuffer(GL_ARRAY_BUFFER, vbo_);
  glEnableVertexAttribArray(static_cast<GLuint>(aPos_));
  glVertexAttribPointer(static_cast<GLuint>(aPos_), 2, GL_FLOAT, GL_FALSE, 0, nullptr);
  glDrawArrays(GL_TRIANGLE_STRIP, 0, 4);
  glDisableVertexAttribArray(static_cast<GLuint>(aPos_));
  glDisable(GL_BLEND);
}

}  // namespace eriface
