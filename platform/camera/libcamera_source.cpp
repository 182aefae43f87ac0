// libcamera capture, following the application lifecycle: open -> configure -> validate ->
// allocate -> start -> requests -> stop -> release (undone in reverse by the destructor).
// Completed requests arrive on libcamera's thread: the luma is copied into a lock-free
// mailbox there and the request goes straight back to the camera.
#include "camera/libcamera_source.hpp"

#include <libcamera/libcamera.h>
#include <libcamera/version.h>
#include <sys/mman.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <thread>
#include <vector>

#include "pipeline/mailbox.hpp"

namespace eriface {
namespace {

namespace lc = libcamera;

// There is no ABI or API stability before 1.0. Written against 0.0.3 (Debian 12); the calls
// used here are unchanged up to 0.7 as far as their headers tell, except where marked.
#if LIBCAMERA_VERSION_MAJOR > 0
#pragma message("eriface: libcamera 1.x is newer than this backend was written for; check the calls below")
#endif

class LibcameraSource final : public FrameSource {
 public:
  explicit LibcameraSource(const LibcameraOptions& o) {
    cm_ = std::make_unique<lc::CameraManager>();
    if (cm_->start() != 0) throw SourceError("libcamera: the camera manager does not start (is /dev/media* readable?)");
    const auto cams = cm_->cameras();
    std::string found;
    for (const auto& c : cams) found += (found.empty() ? "" : ", ") + c->id();
    if (cams.empty())
      throw SourceError("libcamera: no camera found (libcamera " + std::string(cm_->version()) +
                        " lists none: is the camera connected and enabled, e.g. camera_auto_detect=1 on a Raspberry "
                        "Pi? A USB webcam works with --source v4l2:/dev/video0)");
    cam_ = o.id.empty() ? cams.front() : cm_->get(o.id);
    if (!cam_) throw SourceError("libcamera: no camera '" + o.id + "' (found: " + found + ")");
    if (cam_->acquire() != 0) throw SourceError("libcamera: " + cam_->id() + " is in use by another program");
    acquired_ = true;
    config_ = cam_->generateConfiguration({lc::StreamRole::Viewfinder});
    if (!config_ || config_->empty()) throw SourceError("libcamera: " + cam_->id() + " has no viewfinder stream");
    lc::StreamConfiguration& sc = config_->at(0);
    sc.pixelFormat = lc::formats::NV12;
    sc.size = {static_cast<unsigned>(o.width), static_cast<unsigned>(o.height)};
    sc.bufferCount = 4;
    const auto v = config_->validate();
    if (v == lc::CameraConfiguration::Invalid)
      throw SourceError("libcamera: " + cam_->id() + ": no usable configuration");
    if (sc.pixelFormat != lc::formats::NV12 && sc.pixelFormat != lc::formats::YUV420 &&
        sc.pixelFormat != lc::formats::R8)
      throw SourceError("libcamera: " + cam_->id() + " offers " + sc.pixelFormat.toString() +
                        ", not NV12, YUV420 or R8 (try --source v4l2:)");
    if (cam_->configure(config_.get()) != 0) throw SourceError("libcamera: " + cam_->id() + ": configure failed");
    w_ = static_cast<int>(sc.size.width);
    h_ = static_cast<int>(sc.size.height);
    stride_ = static_cast<int>(sc.stride);
    stream_ = sc.stream();
    describe_ = "libcamera:" + cam_->id() + " (" + sc.toString() +
                (v == lc::CameraConfiguration::Adjusted ? ", adjusted" : "") + ")";
    box_.forEachSlot([&](GreyFrame& f) {
      f.pixels.assign(static_cast<size_t>(w_) * static_cast<size_t>(h_), 0);
      f.width = w_;
      f.height = h_;
    });
    alloc_ = std::make_unique<lc::FrameBufferAllocator>(cam_);
    if (alloc_->allocate(stream_) < 0) throw SourceError("libcamera: " + cam_->id() + ": cannot allocate buffers");
    for (const auto& buf : alloc_->buffers(stream_)) {
      const lc::FrameBuffer::Plane& p = buf->planes()[0];
      const size_t len = p.offset + p.length;  // mmap from 0: plane offsets need not be page-aligned
      void* m = ::mmap(nullptr, len, PROT_READ, MAP_SHARED, p.fd.get(), 0);
      if (m == MAP_FAILED) throw SourceError("libcamera: " + cam_->id() + ": cannot map a buffer");
      maps_.push_back({buf.get(), static_cast<uint8_t*>(m), len, p.offset});
      std::unique_ptr<lc::Request> r = cam_->createRequest();
      if (!r || r->addBuffer(stream_, buf.get()) != 0)
        throw SourceError("libcamera: " + cam_->id() + ": cannot make a request");
      requests_.push_back(std::move(r));
    }
    cam_->requestCompleted.connect(this, &LibcameraSource::completed);
    cam_->disconnected.connect(this, &LibcameraSource::gone);
    lc::ControlList controls;
    const int64_t us = static_cast<int64_t>(1e6 / o.fps);
    controls.set(lc::controls::FrameDurationLimits, lc::Span<const int64_t, 2>({us, us}));
    fps_ = o.fps;
    if (cam_->start(&controls) != 0) throw SourceError("libcamera: " + cam_->id() + ": start failed");
    started_ = true;
    for (auto& r : requests_) cam_->queueRequest(r.get());
  }

  ~LibcameraSource() override {
    if (started_) cam_->stop();
    if (cam_) {
      cam_->requestCompleted.disconnect(this);
      cam_->disconnected.disconnect(this);
    }
    requests_.clear();
    for (const Map& m : maps_) ::munmap(m.base, m.length);
    alloc_.reset();
    if (acquired_) cam_->release();
    cam_.reset();
    if (cm_) cm_->stop();
  }

  int width() const override { return w_; }
  int height() const override { return h_; }
  double fps() const override { return fps_; }
  std::string describe() const override { return describe_; }
  const char* lostReason() const override { return "libcamera: the camera was disconnected"; }

  ReadStatus read(GreyFrame& out) override {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
    while (!box_.take()) {
      if (lost_.load(std::memory_order_acquire) || std::chrono::steady_clock::now() > deadline) {
        std::this_thread::sleep_for(std::chrono::milliseconds(500));
        return ReadStatus::Lost;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    const GreyFrame& f = box_.readSlot();
    std::memcpy(out.pixels.data(), f.pixels.data(), f.pixels.size());
    out.width = w_;
    out.height = h_;
    out.sequence = f.sequence;
    out.captureNs = f.captureNs;
    out.timeNs = f.captureNs;
    out.truthIndex = -1;
    return ReadStatus::Frame;
  }

 private:
  struct Map {
    const lc::FrameBuffer* buffer;
    uint8_t* base;
    size_t length, offset;
  };

  // libcamera's thread: copy the luma out, hand the request back.
  void completed(lc::Request* r) {
    if (r->status() == lc::Request::RequestComplete) {
      const lc::FrameBuffer* b = r->buffers().begin()->second;
      for (const Map& m : maps_)
        if (m.buffer == b && b->metadata().status == lc::FrameMetadata::FrameSuccess) {
          GreyFrame& slot = box_.writeSlot();
          for (int y = 0; y < h_; ++y)
            std::memcpy(slot.pixels.data() + static_cast<size_t>(y) * w_,
                        m.base + m.offset + static_cast<size_t>(y) * stride_, static_cast<size_t>(w_));
          slot.sequence = seq_++;
          slot.captureNs = static_cast<int64_t>(b->metadata().timestamp);  // CLOCK_MONOTONIC (CLOCK_BOOTTIME on some)
          box_.publish();
        }
    }
    if (r->status() == lc::Request::RequestCancelled) return;  // stopping
    r->reuse(lc::Request::ReuseBuffers);
    cam_->queueRequest(r);
  }
  void gone() { lost_.store(true, std::memory_order_release); }

  std::unique_ptr<lc::CameraManager> cm_;
  std::shared_ptr<lc::Camera> cam_;
  std::unique_ptr<lc::CameraConfiguration> config_;
  std::unique_ptr<lc::FrameBufferAllocator> alloc_;
  std::vector<std::unique_ptr<lc::Request>> requests_;
  std::vector<Map> maps_;
  lc::Stream* stream_ = nullptr;
  Mailbox<GreyFrame> box_;
  std::atomic<bool> lost_{false};
  bool acquired_ = false, started_ = false;
  int w_ = 0, h_ = 0, stride_ = 0;
  double fps_ = 24;
  uint64_t seq_ = 0;
  std::string describe_;
};

}  // namespace

std::unique_ptr<FrameSource> openLibcameraSource(const LibcameraOptions& o) {
  return std::make_unique<LibcameraSource>(o);
}

}  // namespace eriface
