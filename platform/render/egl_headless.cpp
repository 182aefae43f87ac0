// Surfaceless EGL + GLES2 framebuffer object with CPU downsampling on read-back.
#include "render/egl_headless.hpp"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GLES2/gl2.h>
#include <GLES2/gl2ext.h>

#include <cstring>
#include <mutex>

#include "render/gl_util.hpp"

namespace eriface {
namespace {

std::string eglErr() { return eglErrorString(); }

// EGL displays are not reference-counted: eglTerminate ends every context on the display.
// Several renderers share the one surfaceless display (the synthetic camera and the
// avatar), so the last one to go terminates it.
std::mutex gDisplayMutex;
int gDisplayUsers = 0;

}  // namespace

HeadlessEgl::HeadlessEgl(int width, int height, int supersample)
    : width_(width), height_(height), ss_(supersample < 1 ? 1 : supersample) {
  if (width <= 0 || height <= 0 || width > 8192 || height > 8192)
    throw RenderError("headless renderer: bad size " + std::to_string(width) + "x" + std::to_string(height));
  auto getPlatformDisplay =
      reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
  EGLDisplay dpy = EGL_NO_DISPLAY;
  if (getPlatformDisplay) dpy = getPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  if (dpy == EGL_NO_DISPLAY)
    throw RenderError(
        "EGL: no display on Mesa's surfaceless platform (EGL_MESA_platform_surfaceless); install "
        "libegl-mesa0 and libgl1-mesa-dri, or check EGL_PLATFORM / LIBGL_ALWAYS_SOFTWARE");
  EGLint major = 0, minor = 0;
  {
    std::lock_guard<std::mutex> lock(gDisplayMutex);
    if (!eglInitialize(dpy, &major, &minor))
      throw RenderError("EGL: eglInitialize failed (" + eglErr() + "); is a Mesa driver (llvmpipe) installed?");
    ++gDisplayUsers;
  }
  display_ = dpy;
  if (!eglBindAPI(EGL_OPENGL_ES_API)) throw RenderError("EGL: OpenGL ES is not supported (" + eglErr() + ")");
  const EGLint cfgAttr[] = {EGL_SURFACE_TYPE,
                            EGL_PBUFFER_BIT,
                            EGL_RENDERABLE_TYPE,
                            EGL_OPENGL_ES2_BIT,
                            EGL_RED_SIZE,
                            8,
                            EGL_GREEN_SIZE,
                            8,
                            EGL_BLUE_SIZE,
                            8,
                            EGL_NONE};
  EGLConfig cfg = nullptr;
  EGLint n = 0;
  if (!eglChooseConfig(dpy, cfgAttr, &cfg, 1, &n) || n < 1) {
    // Surfaceless contexts do not need a surface-capable config.
    const EGLint any[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_ES2_BIT, EGL_NONE};
    if (!eglChooseConfig(dpy, any, &cfg, 1, &n) || n < 1)
      throw RenderError("EGL: no config for OpenGL ES 2 (" + eglErr() + ")");
  }
  const EGLint ctxAttr[] = {EGL_CONTEXT_CLIENT_VERSION, 2, EGL_NONE};
  EGLContext ctx = eglCreateContext(dpy, cfg, EGL_NO_CONTEXT, ctxAttr);
  if (ctx == EGL_NO_CONTEXT) throw RenderError("EGL: cannot create a GLES2 context (" + eglErr() + ")");
  context_ = ctx;
  if (!eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx))
    throw RenderError("EGL: eglMakeCurrent without a surface failed (" + eglErr() +
                      "); the driver lacks EGL_KHR_surfaceless_context");

  const char* ext = reinterpret_cast<const char*>(glGetString(GL_EXTENSIONS));
  const bool rgba8 = ext && std::strstr(ext, "GL_OES_rgb8_rgba8");
  const bool depth24 = ext && std::strstr(ext, "GL_OES_depth24");
  glGenFramebuffers(1, &fbo_);
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  glGenRenderbuffers(1, &colorRb_);
  glBindRenderbuffer(GL_RENDERBUFFER, colorRb_);
  glRenderbufferStorage(GL_RENDERBUFFER, rgba8 ? GL_RGBA8_OES : GL_RGBA4, fbWidth(), fbHeight());
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, colorRb_);
  glGenRenderbuffers(1, &depthRb_);
  glBindRenderbuffer(GL_RENDERBUFFER, depthRb_);
  glRenderbufferStorage(GL_RENDERBUFFER, depth24 ? GL_DEPTH_COMPONENT24_OES : GL_DEPTH_COMPONENT16, fbWidth(),
                        fbHeight());
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depthRb_);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    throw RenderError("GLES2: offscreen framebuffer incomplete");
  big_.resize(static_cast<size_t>(fbWidth()) * fbHeight() * 4);
}

HeadlessEgl::~HeadlessEgl() {
  if (display_ && context_) eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_);
  if (fbo_) glDeleteFramebuffers(1, &fbo_);
  if (colorRb_) glDeleteRenderbuffers(1, &colorRb_);
  if (depthRb_) glDeleteRenderbuffers(1, &depthRb_);
  if (display_) {
    eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    if (context_) eglDestroyContext(display_, context_);
    std::lock_guard<std::mutex> lock(gDisplayMutex);
    if (--gDisplayUsers == 0) eglTerminate(display_);
  }
}

void HeadlessEgl::release() {
  if (eglGetCurrentContext() == context_) eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
}

void HeadlessEgl::bind() {
  // Several renderers may live in one thread (the synthetic camera and the avatar): each
  // owns a context, so make ours current before touching GL state.
  // A context is current in one thread at a time: one made in another thread must have been
  // release()d there first.
  if (eglGetCurrentContext() != context_ && !eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_))
    throw RenderError("EGL: cannot make the headless context current in this thread (" + eglErr() +
                      "); release() it in the thread that used it last");
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  glViewport(0, 0, fbWidth(), fbHeight());
}

void HeadlessEgl::readRgba(std::span<uint8_t> rgba) {
  if (rgba.size() < static_cast<size_t>(width_) * height_ * 4)
    throw RenderError("headless renderer: read-back buffer too small");
  bind();
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, fbWidth(), fbHeight(), GL_RGBA, GL_UNSIGNED_BYTE, big_.data());
  const int W = fbWidth(), H = fbHeight(), s = ss_;
  const int area = s * s;
  for (int y = 0; y < height_; ++y) {
    // GL rows are bottom-up.
    uint8_t* out = rgba.data() + static_cast<size_t>(y) * width_ * 4;
    for (int x = 0; x < width_; ++x) {
      int acc[4] = {0, 0, 0, 0};
      for (int dy = 0; dy < s; ++dy) {
        const uint8_t* row =
            big_.data() + (static_cast<size_t>(H - 1 - (y * s + dy)) * W + static_cast<size_t>(x) * s) * 4;
        for (int dx = 0; dx < s; ++dx)
          for (int c = 0; c < 4; ++c) acc[c] += row[dx * 4 + c];
      }
      for (int c = 0; c < 4; ++c) out[x * 4 + c] = static_cast<uint8_t>((acc[c] + area / 2) / area);
    }
  }
}

}  // namespace eriface
