// A V4L2 camera as a FrameSource: format negotiation (GREY, YUYV, NV12, else MJPEG) at the
// wanted size or the nearest one, 24 fps through S_PARM, mmap streaming, the newest frame of
// each wake-up, and recovery from an unplugged camera (stream off, unmap, close, reopen
// with back-off) while the pipeline shows "no camera".
#pragma once

#include <linux/videodev2.h>

#include <array>
#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include "camera/pixel_convert.hpp"
#include "camera/v4l2_io.hpp"
#include "source/frame_source.hpp"

namespace eriface {

struct V4l2Options {
  std::string device = "/dev/video0";
  int width = 320, height = 240;  // wanted; the driver may offer the nearest size
  double fps = 24;
  int input = -1;  // VIDIOC_S_INPUT (capture cards, vivid's HDMI input); -1: the driver's current
  int buffers = 4;
  int pollTimeoutMs = 1000;  // one silent poll is counted; `silentPolls` in a row = lost
  int silentPolls = 2;
  int unusableWakes = 48;                    // wake-ups in a row without a usable frame (2 s at 24 fps) = lost
  int backoffMs = 250, maxBackoffMs = 4000;  // between reopen attempts, doubling
};

// What the capture saw, for tests and the statistics (read from any thread).
struct V4l2Counters {
  std::atomic<uint64_t> frames{0};        // delivered
  std::atomic<uint64_t> replaced{0};      // dequeued but superseded by a newer buffer
  std::atomic<uint64_t> errorBuffers{0};  // V4L2_BUF_FLAG_ERROR or undecodable
  std::atomic<uint64_t> interrupted{0};   // EINTR, retried
  std::atomic<uint64_t> notReady{0};      // EAGAIN from DQBUF
  std::atomic<uint64_t> timeouts{0};      // polls that saw nothing
  std::atomic<uint64_t> losses{0};        // camera lost
  std::atomic<uint64_t> reopens{0};       // camera back
};

class V4l2Source final : public FrameSource {
 public:
  // Opens and starts the camera; throws SourceError naming the device and what to check.
  explicit V4l2Source(const V4l2Options& o, V4l2Io& io = systemV4l2Io());
  ~V4l2Source() override;
  int width() const override { return outW_; }
  int height() const override { return outH_; }
  double fps() const override { return fps_; }
  std::string describe() const override;
  // Frame: `out` holds the newest frame. Lost: the camera is gone (lostReason() says why);
  // call again to retry after the back-off. Never End.
  ReadStatus read(GreyFrame& out) override;
  const char* lostReason() const override { return lostReason_; }

  CameraFormat format() const { return format_; }
  int cameraWidth() const { return camW_; }
  int cameraHeight() const { return camH_; }
  const V4l2Counters& counters() const { return counters_; }

 private:
  struct Buffer {
    void* data = nullptr;
    size_t length = 0;
  };
  // Opens, negotiates, maps and starts; on failure returns a message (and leaves nothing open).
  std::string start();
  void stop();
  ReadStatus lose(const char* reason);
  bool convert(const v4l2_buffer& b, GreyFrame& out);
  bool queue(uint32_t index);
  int xioctlRetry(unsigned long request, void* arg);  // ioctl, retried on EINTR
  int64_t captureTime(const v4l2_buffer& b);          // CLOCK_MONOTONIC, never decreasing

  V4l2Options opt_;
  V4l2Io& io_;
  int fd_ = -1;
  CameraFormat format_ = CameraFormat::Grey;
  int camW_ = 0, camH_ = 0, stride_ = 0, scale_ = 1, outW_ = 0, outH_ = 0;
  double fps_ = 24;
  std::string card_;
  std::vector<Buffer> buffers_;
  std::vector<uint8_t> full_;  // the camera-size grey frame when scale_ > 1
  std::unique_ptr<MjpegDecoder> jpeg_;
  uint64_t sequence_ = 0;
  int64_t lastCaptureNs_ = 0;
  int silent_ = 0, backoffMs_ = 0;
  bool streaming_ = false;
  const char* lostReason_ = "";
  V4l2Counters counters_;
};

}  // namespace eriface
