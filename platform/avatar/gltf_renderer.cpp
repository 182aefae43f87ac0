// The glTF avatar's shaders and buffers.
#include "avatar/gltf_renderer.hpp"

#include <GLES2/gl2.h>

#include <cmath>
#include <cstring>
#include <string>

#include "render/gl_util.hpp"
#include "render/render_target.hpp"

namespace eriface {
namespace {

const char* kVertex = R"(
attribute vec3 a_pos;
attribute vec3 a_nrm;
attribute vec2 a_uv;
attribute vec3 a_col;
uniform mat4 u_model;
uniform mat3 u_normal;
uniform mat4 u_viewProj;
varying vec3 v_nrm;
varying vec3 v_world;
varying vec2 v_uv;
varying vec3 v_col;
void main() {
  vec4 w = u_model * vec4(a_pos, 1.0);
  v_col = a_col;
  v_world = w.xyz;
  v_nrm = u_normal * a_nrm;
  v_uv = a_uv;
  gl_Position = u_viewProj * w;
}
)";

// Wrapped diffuse and a soft specular, as the built-in head's, with the albedo from the
// material's texture (sRGB, taken to linear and back).
const char* kFragment = R"(
#ifdef GL_FRAGMENT_PRECISION_HIGH
precision highp float;
#else
precision mediump float;
#endif
uniform sampler2D u_tex;
uniform vec4 u_colour;
uniform float u_textured;
uniform vec3 u_eye;
uniform vec3 u_keyDir;
uniform vec3 u_key;
uniform vec3 u_fillDir;
uniform vec3 u_fill;
uniform vec3 u_ambient;
varying vec3 v_nrm;
varying vec3 v_world;
varying vec2 v_uv;
varying vec3 v_col;
void main() {
  vec4 tex = mix(vec4(1.0), texture2D(u_tex, v_uv), u_textured);
  vec3 albedo = pow(tex.rgb, vec3(2.2)) * u_colour.rgb * v_col;
  vec3 n = normalize(v_nrm);
  vec3 v = normalize(u_eye - v_world);
  if (dot(n, v) < 0.0) n = -n;
  vec3 l = normalize(u_keyDir);
  float wrap = 0.3;
  float kd = max(0.0, (dot(n, l) + wrap) / (1.0 + wrap));
  float fd = max(0.0, dot(n, normalize(u_fillDir)));
  vec3 h = normalize(l + v);
  float ks = pow(max(dot(n, h), 0.0), 24.0) * 0.08;
  vec3 c = albedo * (u_ambient + u_key * kd + u_fill * fd) + u_key * ks;
  gl_FragColor = vec4(pow(clamp(c, 0.0, 1.0), vec3(1.0 / 2.2)), 1.0);
}
)";

bool powerOfTwo(int v) { return v > 0 && (v & (v - 1)) == 0; }

}  // namespace

GltfRenderer::GltfRenderer(const GltfAvatar& av) {
  program_ = buildGlProgram(kVertex, kFragment, "glTF avatar");
  aPos_ = glGetAttribLocation(program_, "a_pos");
  aNrm_ = glGetAttribLocation(program_, "a_nrm");
  aUv_ = glGetAttribLocation(program_, "a_uv");
  aCol_ = glGetAttribLocation(program_, "a_col");
  u_.locate(program_);
  uTex_ = glGetUniformLocation(program_, "u_tex");
  uColour_ = glGetUniformLocation(program_, "u_colour");
  uTextured_ = glGetUniformLocation(program_, "u_textured");

  GLint maxTex = 0;
  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &maxTex);
  for (const GltfTexture& t : av.textures) {
    if (t.width > maxTex || t.height > maxTex)
      throw RenderError(av.path + ": a " + std::to_string(t.width) + "x" + std::to_string(t.height) +
                        " texture, larger than this GPU's " + std::to_string(maxTex));
    GLuint id = 0;
    glGenTextures(1, &id);
    textures_.push_back(id);
    glBindTexture(GL_TEXTURE_2D, id);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA, t.width, t.height, 0, GL_RGBA, GL_UNSIGNED_BYTE, t.rgba.data());
    const bool pot = powerOfTwo(t.width) && powerOfTwo(t.height);
    if (pot) glGenerateMipmap(GL_TEXTURE_2D);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, pot ? GL_LINEAR_MIPMAP_LINEAR : GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    // GLES2 repeats only power-of-two textures.
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, pot ? GL_REPEAT : GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, pot ? GL_REPEAT : GL_CLAMP_TO_EDGE);
  }

  const size_t nv = av.position.size();
  staging_.resize(nv * 6);
  glGenBuffers(1, &vboDynamic_);
  glBindBuffer(GL_ARRAY_BUFFER, vboDynamic_);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(staging_.size() * sizeof(float)), nullptr, GL_DYNAMIC_DRAW);
  glGenBuffers(1, &vboUv_);
  glBindBuffer(GL_ARRAY_BUFFER, vboUv_);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(av.uv.size() * sizeof(float)), av.uv.data(), GL_STATIC_DRAW);
  glGenBuffers(1, &vboCol_);
  glBindBuffer(GL_ARRAY_BUFFER, vboCol_);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(av.colour.size()), av.colour.data(), GL_STATIC_DRAW);
  glGenBuffers(1, &ibo_);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, ibo_);
  wideIndices_ = nv > 65535;
  if (wideIndices_) {
    const char* ext = reinterpret_cast<const char*>(glGetString(GL_EXTENSIONS));
    if (!ext || !std::strstr(ext, "GL_OES_element_index_uint"))
      throw RenderError(av.path + ": " + std::to_string(nv) +
                        " vertices need 32-bit indices, which this GLES2 driver does not have");
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(av.index.size() * 4), av.index.data(),
                 GL_STATIC_DRAW);
  } else {
    std::vector<uint16_t> narrow(av.index.begin(), av.index.end());
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(narrow.size() * 2), narrow.data(), GL_STATIC_DRAW);
  }
  if (glGetError() != GL_NO_ERROR) throw RenderError("GLES2: uploading the glTF avatar " + av.path + " failed");
}

GltfRenderer::~GltfRenderer() {
  if (!textures_.empty()) glDeleteTextures(static_cast<GLsizei>(textures_.size()), textures_.data());
  if (vboDynamic_) glDeleteBuffers(1, &vboDynamic_);
  if (vboUv_) glDeleteBuffers(1, &vboUv_);
  if (vboCol_) glDeleteBuffers(1, &vboCol_);
  if (ibo_) glDeleteBuffers(1, &ibo_);
  if (program_) glDeleteProgram(program_);
}

void GltfRenderer::draw(const GltfFace& face, const Mat4& model, const Camera& cam, const Lighting& light,
                        int viewportW, int viewportH, Rgb background) {
  interleavePositionsNormals(face.positions().data(), face.normals().data(), face.positions().size(), staging_.data());
  glClearColor(background.r, background.g, background.b, 0.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glCullFace(GL_BACK);
  glFrontFace(GL_CCW);
  glUseProgram(program_);
  u_.set(model, cam, light, viewportW, viewportH);
  glUniform1i(uTex_, 0);

  glBindBuffer(GL_ARRAY_BUFFER, vboDynamic_);
  glBufferSubData(GL_ARRAY_BUFFER, 0, static_cast<GLsizeiptr>(staging_.size() * sizeof(float)), staging_.data());
  glEnableVertexAttribArray(static_cast<GLuint>(aPos_));
  glVertexAttribPointer(static_cast<GLuint>(aPos_), 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
  glEnableVertexAttribArray(static_cast<GLuint>(aNrm_));
  glVertexAttribPointer(static_cast<GLuint>(aNrm_), 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float),
                        reinterpret_cast<const void*>(3 * sizeof(float)));
  glBindBuffer(GL_ARRAY_BUFFER, vboUv_);
  glEnableVertexAttribArray(static_cast<GLuint>(aUv_));
  glVertexAttribPointer(static_cast<GLuint>(aUv_), 2, GL_FLOAT, GL_FALSE, 2 * sizeof(float), nullptr);
  glBindBuffer(GL_ARRAY_BUFFER, vboCol_);
  glEnableVertexAttribArray(static_cast<GLuint>(aCol_));
  glVertexAttribPointer(static_cast<GLuint>(aCol_), 3, GL_UNSIGNED_BYTE, GL_TRUE, 3, nullptr);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, ibo_);
  glActiveTexture(GL_TEXTURE0);
  for (const GltfDraw& d : face.avatar().draws) {
    const bool textured = d.texture >= 0;
    if (textured) glBindTexture(GL_TEXTURE_2D, textures_[static_cast<size_t>(d.texture)]);
    glUniform1f(uTextured_, textured ? 1.0f : 0.0f);
    if (d.doubleSided)
      glDisable(GL_CULL_FACE);
    else
      glEnable(GL_CULL_FACE);
    glUniform4f(uColour_, d.colour[0], d.colour[1], d.colour[2], d.colour[3]);
    const size_t bytes = wideIndices_ ? 4 : 2;
    glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(d.indexCount), wideIndices_ ? GL_UNSIGNED_INT : GL_UNSIGNED_SHORT,
                   reinterpret_cast<const void*>(static_cast<size_t>(d.firstIndex) * bytes));
  }
  glDisableVertexAttribArray(static_cast<GLuint>(aUv_));
  glDisableVertexAttribArray(static_cast<GLuint>(aCol_));
}

Camera gltfFaceCamera(const GltfAvatar& av) {
  Camera c;
  c.fovYDeg = 27.0f;
  // With eye joints the head's size is known from them (a head is about 4.2 eye separations
  // tall, its middle a little below the eyes); otherwise from what is kept.
  const float es = av.fapuEs > 0 ? av.fapuEs * 1024 : av.eyeSeparation;
  const float height = es > 0 ? 4.2f * es : av.boundsMax.y - av.boundsMin.y;
  const Vec3 target{av.eyeMid.x, es > 0 ? av.eyeMid.y - 0.1f * es : (av.boundsMin.y + av.boundsMax.y) / 2, av.eyeMid.z};
  // The head's height fills about 85 % of the picture's.
  const float dist = height / 0.85f / (2 * std::tan(c.fovYDeg * 3.14159265f / 360.0f));
  c.target = target;
  c.eye = {target.x, target.y, target.z + dist};
  return c;
}

}  // namespace eriface
