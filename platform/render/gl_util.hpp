// Small GLES2 / EGL helpers shared by the renderers.
#pragma once

#include <string>

namespace eriface {

// Compiles and links a vertex + fragment shader pair; throws RenderError naming `what` and
// the compiler's log. Needs a current context.
unsigned buildGlProgram(const char* vertexSource, const char* fragmentSource, const char* what);
// The last EGL error as "0x300c".
std::string eglErrorString();

}  // namespace eriface
