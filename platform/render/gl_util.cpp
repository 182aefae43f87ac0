// Shader program building and EGL error text.
#include "render/gl_util.hpp"

#include <EGL/egl.h>
#include <GLES2/gl2.h>

#include <cstdio>

#include "render/render_target.hpp"

namespace eriface {
namespace {

unsigned compileShader(unsigned type, const char* src, const char* what) {
  const unsigned s = glCreateShader(type);
  glShaderSource(s, 1, &src, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[1024] = {};
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    glDeleteShader(s);
    throw RenderError(std::string("GLES2: ") + what + " shader does not compile: " + log);
  }
  return s;
}

}  // namespace

unsigned buildGlProgram(const char* vertexSource, const char* fragmentSource, const char* what) {
  const unsigned vs = compileShader(GL_VERTEX_SHADER, vertexSource, what);
  const unsigned fs = compileShader(GL_FRAGMENT_SHADER, fragmentSource, what);
  const unsigned p = glCreateProgram();
  glAttachShader(p, vs);
  glAttachShader(p, fs);
  glLinkProgram(p);
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint ok = 0;
  glGetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) {
    glDeleteProgram(p);
    throw RenderError(std::string("GLES2: ") + what + " program does not link");
  }
  return p;
}

std::string eglErrorString() {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%04x", eglGetError());
  return buf;
}

}  // namespace eriface
