// DRM/KMS + GBM + EGL: the kmscube sequence (legacy mode setting) as steps, card -> connector
// -> mode -> CRTC -> GBM surface -> EGL context -> first frame, with every failure named.
#include "display/kms_display.hpp"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GLES2/gl2.h>
#include <GLES2/gl2ext.h>
#include <fcntl.h>
#include <gbm.h>
#include <poll.h>
#include <sys/mman.h>
#include <unistd.h>
#include <xf86drm.h>
#include <xf86drmMode.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <vector>

#include "render/gl_util.hpp"

namespace eriface {
namespace {

std::string eglErr() { return eglErrorString(); }

std::string connectorName(const drmModeConnector* c) {
  const char* t = drmModeGetConnectorTypeName(c->connector_type);
  return std::string(t ? t : "Unknown") + "-" + std::to_string(c->connector_type_id);
}

std::string modeName(const drmModeModeInfo& m) {
  return std::to_string(m.hdisplay) + "x" + std::to_string(m.vdisplay) + "@" + std::to_string(m.vrefresh);
}

bool modeMatches(const drmModeModeInfo& m, const std::string& want) {
  int w = 0, h = 0, hz = 0;
  const int n = std::sscanf(want.c_str(), "%dx%d@%d", &w, &h, &hz);
  return n >= 2 && m.hdisplay == w && m.vdisplay == h && (n < 3 || static_cast<int>(m.vrefresh) == hz);
}

struct FbHolder {
  int fd;
  uint32_t fb;
};

void destroyFb(gbm_bo*, void* data) {
  auto* h = static_cast<FbHolder*>(data);
  if (h->fb) drmModeRmFB(h->fd, h->fb);
  delete h;
}

void onFlip(int, unsigned, unsigned sec, unsigned usec, void* user) {
  // DRM timestamps are CLOCK_MONOTONIC (DRM_CAP_TIMESTAMP_MONOTONIC, the default since 3.x).
  *static_cast<int64_t*>(user) = static_cast<int64_t>(sec) * 1000000000 + static_cast<int64_t>(usec) * 1000;
}

std::string openHint(const std::string& dev, int e) {
  if (e == EACCES || e == EPERM)
    return "display: " + dev + ": permission denied (the user needs the groups video and render; the service has them)";
  return "display: " + dev + ": " + std::strerror(e) +
         " (ls /dev/dri; is a KMS driver loaded: vc4 on a Raspberry Pi, " + "bochs-drm or virtio-gpu in a VM?)";
}

}  // namespace

KmsDisplay::KmsDisplay(const KmsOptions& o) {
  std::unique_ptr<drmModeRes, void (*)(drmModeRes*)> resources(openCard(o.device), drmModeFreeResources);
  try {
    becomeMaster();
    std::unique_ptr<drmModeConnector, void (*)(drmModeConnector*)> connector(pickConnector(*resources, o.connector),
                                                                             drmModeFreeConnector);
    pickMode(*connector, o.mode);
    pickCrtc(*resources, *connector);
    createGbmSurface();
    createEglContext();
    if (softwareRenderer()) createCopyPath();
    showFirstFrame();
    describe_ = "kms:" + dev_ + " " + connectorName(connector.get()) + " " + modeName(*mode_) +
                (copyPath_ ? " (software GL, copied)" : "");
  } catch (...) {
    teardown();
    throw;
  }
}

[[noreturn]] void KmsDisplay::fail(const std::string& what) const {
  throw RenderError("display: " + dev_ + ": " + what);
}

// The card: the one asked for, else the first primary node with KMS resources.
drmModeRes* KmsDisplay::openCard(const std::string& device) {
  if (!device.empty()) {
    dev_ = device;
    fd_ = ::open(dev_.c_str(), O_RDWR | O_CLOEXEC);
    if (fd_ < 0) throw RenderError(openHint(dev_, errno));
    drmModeRes* res = drmModeGetResources(fd_);
    if (!res) {
      ::close(fd_);
      fd_ = -1;
      throw RenderError("display: " + dev_ + ": not a KMS device (drmModeGetResources failed; a render node?)");
    }
    return res;
  }
  drmModeRes* res = nullptr;
  drmDevicePtr devs[16];
  const int n = drmGetDevices2(0, devs, 16);
  for (int i = 0; i < n && fd_ < 0; ++i) {
    if (!(devs[i]->available_nodes & (1 << DRM_NODE_PRIMARY))) continue;
    const int fd = ::open(devs[i]->nodes[DRM_NODE_PRIMARY], O_RDWR | O_CLOEXEC);
    if (fd < 0) continue;
    if ((res = drmModeGetResources(fd))) {
      fd_ = fd;
      dev_ = devs[i]->nodes[DRM_NODE_PRIMARY];
    } else {
      ::close(fd);
    }
  }
  if (n > 0) drmFreeDevices(devs, n);
  if (fd_ < 0)
    throw RenderError(
        "display: no DRM/KMS device (no /dev/dri/card* with mode setting): is a display driver loaded (vc4-kms-v3d "
        "on a Raspberry Pi, bochs-drm or virtio-gpu in a VM) and a screen connected? Set [display] device, or use "
        "--display headless");
  return res;
}

void KmsDisplay::becomeMaster() {
  if (!drmIsMaster(fd_) && drmSetMaster(fd_) != 0)
    fail(
        "not DRM master: another program holds the display (a desktop, a compositor, another eriface); stop it, "
        "or run from a text console");
}

// The connector asked for, else the first connected one with modes.
drmModeConnector* KmsDisplay::pickConnector(const drmModeRes& res, const std::string& want) {
  drmModeConnector* conn = nullptr;
  std::string seen;
  for (int i = 0; i < res.count_connectors && !conn; ++i) {
    drmModeConnector* c = drmModeGetConnector(fd_, res.connectors[i]);
    if (!c) continue;
    const std::string name = connectorName(c);
    seen +=
        (seen.empty() ? "" : ", ") + name + (c->connection == DRM_MODE_CONNECTED ? " (connected)" : " (not connected)");
    const bool wanted = want.empty() ? c->connection == DRM_MODE_CONNECTED && c->count_modes > 0 : name == want;
    if (wanted)
      conn = c;
    else
      drmModeFreeConnector(c);
  }
  if (!conn)
    fail((want.empty() ? std::string("no connected screen") : "no connector " + want) +
         " (connectors: " + (seen.empty() ? "none" : seen) + "; set [display] connector)");
  if (conn->connection != DRM_MODE_CONNECTED || conn->count_modes == 0) {
    const std::string name = connectorName(conn);
    drmModeFreeConnector(conn);
    fail("connector " + name + " has no screen connected");
  }
  connectorId_ = conn->connector_id;
  return conn;
}

// The mode asked for (WxH or WxH@Hz), else the preferred one, else the largest.
void KmsDisplay::pickMode(const drmModeConnector& conn, const std::string& want) {
  const drmModeModeInfo* mode = nullptr;
  std::string modes;
  for (int i = 0; i < conn.count_modes; ++i) {
    const drmModeModeInfo& m = conn.modes[i];
    if (i < 12) modes += (modes.empty() ? "" : ", ") + modeName(m);
    if (!want.empty()) {
      if (!mode && modeMatches(m, want)) mode = &m;
    } else if (m.type & DRM_MODE_TYPE_PREFERRED) {
      mode = &m;
      break;
    } else if (!mode || m.hdisplay * m.vdisplay > mode->hdisplay * mode->vdisplay) {
      mode = &m;
    }
  }
  if (!mode) fail("connector " + connectorName(&conn) + " has no mode " + want + " (it has " + modes + ")");
  mode_ = new drmModeModeInfo(*mode);
  w_ = mode->hdisplay;
  h_ = mode->vdisplay;
}

// The CRTC: the encoder's, else the first one an encoder of this connector can drive.
void KmsDisplay::pickCrtc(const drmModeRes& res, const drmModeConnector& conn) {
  if (conn.encoder_id)
    if (drmModeEncoder* enc = drmModeGetEncoder(fd_, conn.encoder_id)) {
      crtcId_ = enc->crtc_id;
      drmModeFreeEncoder(enc);
    }
  for (int e = 0; e < conn.count_encoders && !crtcId_; ++e) {
    drmModeEncoder* enc = drmModeGetEncoder(fd_, conn.encoders[e]);
    if (!enc) continue;
    for (int c = 0; c < res.count_crtcs; ++c)
      if (enc->possible_crtcs & (1u << c)) {
        crtcId_ = res.crtcs[c];
        break;
      }
    drmModeFreeEncoder(enc);
  }
  if (!crtcId_) fail("no CRTC can drive connector " + connectorName(&conn));
  savedCrtc_ = drmModeGetCrtc(fd_, crtcId_);
}

void KmsDisplay::createGbmSurface() {
  gbm_ = gbm_create_device(fd_);
  if (!gbm_) fail("gbm_create_device failed (Mesa's libgbm1 and a DRI driver are needed)");
  surface_ = gbm_surface_create(gbm_, static_cast<uint32_t>(w_), static_cast<uint32_t>(h_), GBM_FORMAT_XRGB8888,
                                GBM_BO_USE_SCANOUT | GBM_BO_USE_RENDERING);
  if (!surface_) fail("gbm_surface_create " + std::to_string(w_) + "x" + std::to_string(h_) + " XRGB8888 failed");
}

void KmsDisplay::createEglContext() {
  auto getPlatformDisplay =
      reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
  EGLDisplay dpy = getPlatformDisplay ? getPlatformDisplay(EGL_PLATFORM_GBM_KHR, gbm_, nullptr) : EGL_NO_DISPLAY;
  if (dpy == EGL_NO_DISPLAY) fail("EGL has no GBM platform (EGL_KHR_platform_gbm; install libegl-mesa0)");
  if (!eglInitialize(dpy, nullptr, nullptr)) fail("eglInitialize on GBM failed (" + eglErr() + ")");
  display_ = dpy;
  eglBindAPI(EGL_OPENGL_ES_API);
  const EGLint want[] = {
      EGL_SURFACE_TYPE,    EGL_WINDOW_BIT,     EGL_RED_SIZE, 8, EGL_GREEN_SIZE, 8, EGL_BLUE_SIZE, 8, EGL_DEPTH_SIZE, 16,
      EGL_RENDERABLE_TYPE, EGL_OPENGL_ES2_BIT, EGL_NONE};
  EGLint count = 0;
  eglChooseConfig(dpy, want, nullptr, 0, &count);
  std::vector<EGLConfig> cfgs(static_cast<size_t>(count > 0 ? count : 1));
  eglChooseConfig(dpy, want, cfgs.data(), count, &count);
  EGLConfig cfg = nullptr;
  for (EGLint i = 0; i < count && !cfg; ++i) {  // the config whose visual is the GBM format
    EGLint id = 0;
    if (eglGetConfigAttrib(dpy, cfgs[static_cast<size_t>(i)], EGL_NATIVE_VISUAL_ID, &id) && id == GBM_FORMAT_XRGB8888)
      cfg = cfgs[static_cast<size_t>(i)];
  }
  if (!cfg) fail("no EGL config matches the GBM format XRGB8888");
  const EGLint ctxAttr[] = {EGL_CONTEXT_CLIENT_VERSION, 2, EGL_NONE};
  context_ = eglCreateContext(dpy, cfg, EGL_NO_CONTEXT, ctxAttr);
  if (context_ == EGL_NO_CONTEXT) fail("cannot create a GLES2 context (" + eglErr() + ")");
  eglSurface_ = eglCreateWindowSurface(dpy, cfg, reinterpret_cast<EGLNativeWindowType>(surface_), nullptr);
  if (eglSurface_ == EGL_NO_SURFACE) fail("cannot create the EGL window surface (" + eglErr() + ")");
  if (!eglMakeCurrent(dpy, eglSurface_, eglSurface_, context_)) fail("eglMakeCurrent failed (" + eglErr() + ")");
}

// A first frame, and the mode set with it: a failure here is a start-up error.
void KmsDisplay::showFirstFrame() {
  if (copyPath_) {  // dumb buffer 0 is cleared already
    if (drmModeSetCrtc(fd_, crtcId_, dumb_[0].fb, 0, 0, &connectorId_, 1, mode_) != 0)
      fail(std::string("drmModeSetCrtc: ") + std::strerror(errno) +
           (errno == EACCES || errno == EPERM ? " (not DRM master: another program holds the display)" : ""));
    back_ = 1;
    return;
  }
  glClearColor(0, 0, 0, 1);
  glClear(GL_COLOR_BUFFER_BIT);
  eglSwapBuffers(display_, eglSurface_);
  gbm_bo* bo = gbm_surface_lock_front_buffer(surface_);
  const uint32_t fb = bo ? framebufferFor(bo) : 0;
  if (!fb) fail("cannot make a DRM framebuffer for the first frame");
  if (drmModeSetCrtc(fd_, crtcId_, fb, 0, 0, &connectorId_, 1, mode_) != 0)
    fail(std::string("drmModeSetCrtc: ") + std::strerror(errno) +
         (errno == EACCES || errno == EPERM ? " (not DRM master: another program holds the display)" : ""));
  prevBo_ = bo;
}

KmsDisplay::~KmsDisplay() { teardown(); }

void KmsDisplay::teardown() {
  if (fd_ >= 0 && flipPending_) {  // let a flip in flight land before its buffer goes
    pollfd p{fd_, POLLIN, 0};
    drmEventContext ev{};
    ev.version = 2;
    ev.page_flip_handler = onFlip;
    if (::poll(&p, 1, 100) == 1) drmHandleEvent(fd_, &ev);
  }
  if (savedCrtc_) {
    drmModeCrtc* c = savedCrtc_;
    if (c->buffer_id) drmModeSetCrtc(fd_, c->crtc_id, c->buffer_id, c->x, c->y, &connectorId_, 1, &c->mode);
    drmModeFreeCrtc(c);
    savedCrtc_ = nullptr;
  }
  destroyCopyPath();
  if (display_) {
    eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    if (eglSurface_) eglDestroySurface(display_, eglSurface_);
    if (context_) eglDestroyContext(display_, context_);
    eglTerminate(display_);
    display_ = nullptr;
  }
  if (prevBo_ && surface_) gbm_surface_release_buffer(surface_, prevBo_);
  prevBo_ = nullptr;
  if (surface_) gbm_surface_destroy(surface_);
  surface_ = nullptr;
  if (gbm_) gbm_device_destroy(gbm_);
  gbm_ = nullptr;
  delete mode_;
  mode_ = nullptr;
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

// A device that went away (unplugged, its driver unbound) fails every ioctl with ENODEV.
// On the GBM path the device is asked before each frame is drawn, and before its swap, with
// an ioctl that allocates nothing: a loss is an error here. (With a software GL driver Mesa
// does not draw into the device's buffers at all, and the copy path below, whose flip fails
// cleanly, asks nothing.)
void KmsDisplay::checkDevice() const {
  uint64_t cap = 0;
  if (drmGetCap(fd_, DRM_CAP_DUMB_BUFFER, &cap) != 0 && (errno == ENODEV || errno == EIO))
    throw RenderError("display: " + dev_ + " went away (" + std::strerror(errno) + ")");
}

void KmsDisplay::bind() {
  if (!copyPath_) checkDevice();  // the copy path's own flip fails cleanly: no question needed
  if (eglGetCurrentContext() != context_ && !eglMakeCurrent(display_, eglSurface_, eglSurface_, context_))
    throw RenderError("display: cannot make the KMS context current in this thread (" + eglErr() + ")");
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);  // 0, the window's, unless on the copy path
  glViewport(0, 0, w_, h_);
}

void KmsDisplay::release() {
  if (eglGetCurrentContext() == context_) eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
}

uint32_t KmsDisplay::framebufferFor(gbm_bo* bo) {
  // The DRM framebuffer is made once per GBM buffer and kept on it (GBM recycles buffers).
  if (auto* h = static_cast<FbHolder*>(gbm_bo_get_user_data(bo))) return h->fb;
  uint32_t fb = 0;
  const uint32_t handles[4] = {gbm_bo_get_handle(bo).u32}, strides[4] = {gbm_bo_get_stride(bo)}, offsets[4] = {0};
  if (drmModeAddFB2(fd_, gbm_bo_get_width(bo), gbm_bo_get_height(bo), gbm_bo_get_format(bo), handles, strides, offsets,
                    &fb, 0) != 0 &&
      drmModeAddFB(fd_, gbm_bo_get_width(bo), gbm_bo_get_height(bo), 24, 32, gbm_bo_get_stride(bo), handles[0], &fb) !=
          0)
    return 0;
  gbm_bo_set_user_data(bo, new FbHolder{fd_, fb}, destroyFb);  // once per buffer, at the first frames
  return fb;
}

int64_t KmsDisplay::flipAndWait(uint32_t fb) {
  if (drmModePageFlip(fd_, crtcId_, fb, DRM_MODE_PAGE_FLIP_EVENT, &flipNs_) != 0)
    throw RenderError(std::string("display: page flip failed: ") + std::strerror(errno));
  flipPending_ = true;
  drmEventContext ev{};
  ev.version = 2;
  ev.page_flip_handler = onFlip;
  while (flipPending_) {
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, 1000);
    if (r < 0 && errno == EINTR) continue;  // a signal is not a failed flip
    if (r <= 0) throw RenderError("display: no page-flip event within 1 s (the display stopped?)");
    // A device that went away (unplugged, its driver unbound) wakes poll with an error or
    // hang-up, or fails the read: never spin on it.
    if (p.revents & (POLLERR | POLLHUP | POLLNVAL))
      throw RenderError("display: " + dev_ + " went away while waiting for a page flip");
    const int64_t before = flipNs_;
    flipNs_ = 0;
    if (drmHandleEvent(fd_, &ev) != 0)
      throw RenderError(std::string("display: reading the page-flip event failed: ") + std::strerror(errno));
    if (flipNs_ != 0)
      flipPending_ = false;
    else
      flipNs_ = before;
  }
  return flipNs_;
}

int64_t KmsDisplay::finish(std::span<uint8_t>) {
  if (copyPath_) return finishCopy();
  gbm_surface* surface = surface_;
  checkDevice();  // again: it may have gone while the frame was drawn
  if (!eglSwapBuffers(display_, eglSurface_)) throw RenderError("display: eglSwapBuffers failed (" + eglErr() + ")");
  gbm_bo* bo = gbm_surface_lock_front_buffer(surface);
  if (!bo) throw RenderError("display: no front buffer after the swap");
  const uint32_t fb = framebufferFor(bo);
  if (!fb) throw RenderError(std::string("display: drmModeAddFB failed: ") + std::strerror(errno));
  const int64_t t = flipAndWait(fb);
  if (prevBo_) gbm_surface_release_buffer(surface, prevBo_);
  prevBo_ = bo;
  ++flips_;
  return t;
}

// ---- the copy path ---------------------------------------------------------------------------
// With a software GL driver (llvmpipe or softpipe: a display without a GPU driver of its
// own, such as a USB display adapter or a VM's virtual card), Mesa's kms_swrast draws into
// the device's dumb buffers and maps one by an ioctl at each frame; when the device has gone
// away that ioctl fails, Mesa's rasterizer threads write through the null pointer it gives,
// and the process dies of a SIGSEGV in the driver (the kiosk VM's display step: "segfault
// at 100 ... in zink_dri.so", a removal between the frame's device check and Mesa's map).
// No check before the frame closes that window. So there the frame is drawn off-screen, in
// the driver's own memory (a surfaceless context and a framebuffer object), and this class
// alone touches the device: glReadPixels, a copy into one of two dumb buffers it mapped at
// start (a removed device's mapping stays writable: TTM drivers such as bochs-drm map a
// dummy page in its place, GEM-shmem ones keep their pages while the mapping holds them),
// and the page flip, whose ioctl fails cleanly. The copy costs a read-back and a pass over
// the frame (640x480: 1.2 MB); a GPU driver (vc4/v3d on a Raspberry Pi) keeps the
// zero-copy GBM path.
bool KmsDisplay::softwareRenderer() const {
  const char* r = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  const std::string name = r ? r : "";
  return name.find("llvmpipe") != std::string::npos || name.find("softpipe") != std::string::npos;
}

void KmsDisplay::createCopyPath() {
  const char* ext = eglQueryString(display_, EGL_EXTENSIONS);
  if (!ext || !std::strstr(ext, "EGL_KHR_surfaceless_context")) return;  // the GBM path, as before
  if (!eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_))
    fail("eglMakeCurrent without a surface failed (" + eglErr() + ")");
  eglDestroySurface(display_, eglSurface_);
  eglSurface_ = nullptr;
  gbm_surface_destroy(surface_);
  surface_ = nullptr;
  copyPath_ = true;
  glGenFramebuffers(1, &fbo_);
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  glGenRenderbuffers(1, &colorRb_);
  glBindRenderbuffer(GL_RENDERBUFFER, colorRb_);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8_OES, w_, h_);  // llvmpipe has OES_rgb8_rgba8
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, colorRb_);
  glGenRenderbuffers(1, &depthRb_);
  glBindRenderbuffer(GL_RENDERBUFFER, depthRb_);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT16, w_, h_);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depthRb_);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    fail("the off-screen framebuffer for the software renderer is incomplete");
  readback_.assign(static_cast<size_t>(w_) * static_cast<size_t>(h_) * 4, 0);
  createDumbBuffer(0);
  createDumbBuffer(1);
}

void KmsDisplay::createDumbBuffer(int i) {
  DumbBuffer& d = dumb_[i];
  drm_mode_create_dumb c{};
  c.width = static_cast<uint32_t>(w_);
  c.height = static_cast<uint32_t>(h_);
  c.bpp = 32;
  if (drmIoctl(fd_, DRM_IOCTL_MODE_CREATE_DUMB, &c) != 0)
    fail(std::string("cannot create a dumb buffer: ") + std::strerror(errno));
  d.handle = c.handle;
  d.pitch = c.pitch;
  d.size = c.size;
  if (drmModeAddFB(fd_, static_cast<uint32_t>(w_), static_cast<uint32_t>(h_), 24, 32, d.pitch, d.handle, &d.fb) != 0)
    fail(std::string("drmModeAddFB on a dumb buffer failed: ") + std::strerror(errno));
  drm_mode_map_dumb m{};
  m.handle = d.handle;
  if (drmIoctl(fd_, DRM_IOCTL_MODE_MAP_DUMB, &m) != 0)
    fail(std::string("cannot map a dumb buffer: ") + std::strerror(errno));
  void* p = ::mmap(nullptr, d.size, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, static_cast<off_t>(m.offset));
  if (p == MAP_FAILED) fail(std::string("mmap of a dumb buffer failed: ") + std::strerror(errno));
  d.map = static_cast<uint8_t*>(p);
  std::memset(d.map, 0, d.size);  // black: XRGB8888 0
}

void KmsDisplay::destroyCopyPath() {
  if (fbo_ && display_ && eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_)) {
    glDeleteFramebuffers(1, &fbo_);
    glDeleteRenderbuffers(1, &colorRb_);
    glDeleteRenderbuffers(1, &depthRb_);
  }
  fbo_ = colorRb_ = depthRb_ = 0;
  for (DumbBuffer& d : dumb_) {
    if (d.map) ::munmap(d.map, d.size);
    if (d.fb) drmModeRmFB(fd_, d.fb);
    if (d.handle) {
      drm_mode_destroy_dumb x{};
      x.handle = d.handle;
      drmIoctl(fd_, DRM_IOCTL_MODE_DESTROY_DUMB, &x);  // fails on a device that went away: nothing to free then
    }
    d = DumbBuffer{};
  }
  copyPath_ = false;
}

int64_t KmsDisplay::finishCopy() {
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, w_, h_, GL_RGBA, GL_UNSIGNED_BYTE, readback_.data());
  // GL's rows are bottom-up and its bytes R, G, B, A; the scan-out's XRGB8888 is top-down,
  // B, G, R, X in memory.
  DumbBuffer& d = dumb_[back_];
  const size_t row = static_cast<size_t>(w_) * 4;
  for (int y = 0; y < h_; ++y) {
    const uint8_t* src = readback_.data() + static_cast<size_t>(h_ - 1 - y) * row;
    uint8_t* dst = d.map + static_cast<size_t>(y) * d.pitch;
    for (int x = 0; x < w_; ++x) {
      uint32_t v;
      std::memcpy(&v, src + 4 * x, 4);
      v = (v & 0x0000ff00u) | ((v >> 16) & 0xffu) | ((v & 0xffu) << 16);
      std::memcpy(dst + 4 * x, &v, 4);
    }
  }
  const int64_t t = flipAndWait(d.fb);
  back_ ^= 1;
  ++flips_;
  return t;
}

}  // namespace eriface
