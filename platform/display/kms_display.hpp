// The kiosk's screen: DRM/KMS + GBM + EGL (legacy mode setting with page flips), as a
// RenderTarget. Device, connector and mode come from the config or are chosen as a kiosk
// wants them (first card with KMS resources, first connected connector, preferred mode).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "render/render_target.hpp"

// libdrm's and GBM's types (their headers stay out of this one).
struct _drmModeRes;
struct _drmModeConnector;
struct _drmModeModeInfo;
struct _drmModeCrtc;
struct gbm_device;
struct gbm_surface;
struct gbm_bo;

namespace eriface {

struct KmsOptions {
  std::string device;     // /dev/dri/cardN; empty: the first primary node with KMS resources
  std::string connector;  // e.g. HDMI-A-1, Virtual-1; empty: the first connected one
  std::string mode;       // WxH or WxH@Hz; empty: the preferred mode, else the largest
};

class KmsDisplay final : public RenderTarget {
 public:
  // Opens the device, becomes DRM master, sets the mode and shows a first (cleared) frame.
  // Throws RenderError naming the device and what to check. The context is left current.
  explicit KmsDisplay(const KmsOptions& o);
  ~KmsDisplay() override;  // restores the CRTC as it was
  KmsDisplay(const KmsDisplay&) = delete;
  KmsDisplay& operator=(const KmsDisplay&) = delete;

  int width() const override { return w_; }
  int height() const override { return h_; }
  int fbWidth() const override { return w_; }
  int fbHeight() const override { return h_; }
  void bind() override;
  void release() override;
  // eglSwapBuffers, page flip, wait for its event; returns the flip's timestamp.
  int64_t finish(std::span<uint8_t> rgba) override;
  bool readsBack() const override { return false; }
  std::string describe() const override { return describe_; }
  uint64_t flips() const { return flips_; }

 private:
  // The constructor's steps, in order; each names what failed (RenderError).
  _drmModeRes* openCard(const std::string& device);
  void becomeMaster();
  _drmModeConnector* pickConnector(const _drmModeRes& res, const std::string& want);
  void pickMode(const _drmModeConnector& conn, const std::string& want);
  void pickCrtc(const _drmModeRes& res, const _drmModeConnector& conn);
  void createGbmSurface();
  void createEglContext();
  void showFirstFrame();
  [[noreturn]] void fail(const std::string& what) const;
  void teardown();  // undoes what the constructor did, in reverse; safe to call twice
  uint32_t framebufferFor(gbm_bo* bo);
  int64_t flipAndWait(uint32_t fb);
  void checkDevice() const;  // throws RenderError when the device went away
  // The copy path (a software GL driver): see createCopyPath() in the .cpp.
  bool softwareRenderer() const;
  void createCopyPath();
  void createDumbBuffer(int i);
  void destroyCopyPath();
  int64_t finishCopy();

  std::string dev_;
  int fd_ = -1;
  int w_ = 0, h_ = 0;
  uint32_t connectorId_ = 0, crtcId_ = 0;
  _drmModeModeInfo* mode_ = nullptr;   // kept for SetCrtc
  _drmModeCrtc* savedCrtc_ = nullptr;  // to restore
  gbm_device* gbm_ = nullptr;
  gbm_surface* surface_ = nullptr;
  gbm_bo* prevBo_ = nullptr;  // the buffer on screen
  // EGL's handles are opaque pointers in Khronos' own headers (EGLDisplay, EGLContext and
  // EGLSurface are void*), kept as such so that <EGL/egl.h> stays out of this header.
  void* display_ = nullptr;
  void* context_ = nullptr;
  void* eglSurface_ = nullptr;
  // The copy path: GL draws into an off-screen framebuffer in the driver's own memory; each
  // frame is read back and copied into one of two dumb buffers of ours, which are flipped.
  bool copyPath_ = false;
  unsigned fbo_ = 0, colorRb_ = 0, depthRb_ = 0;  // GLuint
  struct DumbBuffer {
    uint32_t handle = 0, pitch = 0, fb = 0;
    uint64_t size = 0;
    uint8_t* map = nullptr;
  };
  DumbBuffer dumb_[2];
  int back_ = 0;                   // the dumb buffer the next frame goes to
  std::vector<uint8_t> readback_;  // the frame as glReadPixels gives it (RGBA, bottom-up)
  bool flipPending_ = false;
  int64_t flipNs_ = 0;
  uint64_t flips_ = 0;
  std::string describe_;
};

}  // namespace eriface
