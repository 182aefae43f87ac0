// A V4L2 capture driver in the test process, behaving as the kernel's vb2 drivers do
// (errno values, format adjustment, buffer queues, poll flags, disconnect), with faults
// that a test schedules by frame number.
#pragma once

#include <linux/videodev2.h>
#include <poll.h>
#include <sys/mman.h>
#include <sys/time.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "camera/v4l2_io.hpp"

namespace eriface::test {

enum class Fault {
  ErrorFlag,     // this frame comes back with V4L2_BUF_FLAG_ERROR
  Burst,         // this frame and the next two are ready at one wake-up
  PollEintr,     // the poll before this frame fails with EINTR
  DqbufEintr,    // the first DQBUF for this frame fails with EINTR
  SpuriousWake,  // poll says readable, DQBUF says EAGAIN, then the frame comes
  Silent,        // one poll times out before this frame
  Unplug,        // the camera disappears before this frame
  BadIndex,      // DQBUF for this frame reports a buffer index the driver never gave
};

class FakeV4l2 final : public V4l2Io {
 public:
  FakeV4l2() { used_.reserve(256); }
  std::string node = "/dev/video0";
  std::string card = "fake camera";
  uint32_t caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
  std::vector<uint32_t> formats{V4L2_PIX_FMT_YUYV};
  std::vector<std::pair<int, int>> sizes{{320, 240}, {640, 480}};
  int padding = 0;            // extra bytes per row (bytesperline > the row)
  int inputs = 1, input = 0;  // VIDIOC_S_INPUT
  std::map<uint64_t, Fault> faults;
  int failedOpensAfterUnplug = 3;           // opens that fail with ENOENT before the camera is back
  std::vector<std::vector<uint8_t>> jpegs;  // MJPEG: frame n is jpegs[n % size]
  // A driver that misbehaves: per frame a bytesused other than the frame's size, a
  // timestamp other than the capture time (CLOCK_MONOTONIC, as vb2 stamps it), other
  // timestamp flags; the frame interval S_PARM reports back (numerator 0: what was asked).
  std::map<uint64_t, uint32_t> bytesusedOf;
  std::map<uint64_t, timeval> timestampOf;
  uint32_t timestampFlags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
  v4l2_fract reportedInterval{0, 0};
  bool blankFrames = false;  // leave the buffers' bytes as they are (fuzzing: faster)

  // What happened.
  uint64_t produced = 0;       // frames the "sensor" made
  int64_t lastDelivered = -1;  // frame number of the last good buffer dequeued
  int openFds = 0, mapped = 0, opens = 0;
  int backoffTotalMs = 0;
  bool unplugged = false;

  // The luma of frame n at (x, y); chroma is derived from it.
  static uint8_t luma(uint64_t n, int x, int y) {
    return static_cast<uint8_t>((x * 3 + y * 5 + static_cast<int>(n) * 7) & 0xFF);
  }

  int open(const char* path, int) override {
    ++opens;
    if (unplugged && failedOpensLeft_ > 0) {
      --failedOpensLeft_;
      errno = ENOENT;
      return -1;
    }
    if (unplugged) replug();
    if (path != node) {
      errno = ENOENT;
      return -1;
    }
    ++openFds;
    return kFd;
  }
  int close(int fd) override {
    if (fd != kFd || openFds == 0) {
      errno = EBADF;
      return -1;
    }
    --openFds;
    if (openFds == 0) freeBuffers();
    return 0;
  }
  void* mmap(size_t length, int fd, off_t offset) override {
    const size_t i = static_cast<size_t>(offset) / kPage;
    if (fd != kFd || unplugged || i >= bufs_.size() || length != bufs_[i].data.size()) {
      errno = EINVAL;
      return MAP_FAILED;
    }
    ++mapped;
    return bufs_[i].data.data();
  }
  int munmap(void*, size_t) override {
    --mapped;
    return 0;
  }
  int poll(int fd, short, int, short& revents) override {
    revents = 0;
    if (fd != kFd) return errno = EBADF, -1;
    if (unplugged) return revents = POLLERR | POLLHUP, 1;
    if (!streaming_) return revents = POLLERR, 1;  // vb2: polling a stopped queue
    if (!done_.empty()) return revents = POLLIN, 1;
    auto f = faults.find(produced);
    if (f != faults.end() && !consumed(produced)) {
      switch (f->second) {
        case Fault::PollEintr:
          markConsumed(produced);
          return errno = EINTR, -1;
        case Fault::Silent:
          markConsumed(produced);
          return 0;
        case Fault::SpuriousWake:
          markConsumed(produced);
          spurious_ = true;
          return revents = POLLIN, 1;
        case Fault::Unplug:
          markConsumed(produced);
          unplug();
          return revents = POLLERR | POLLHUP, 1;
        default:
          break;
      }
    }
    const int n = f != faults.end() && f->second == Fault::Burst ? 3 : 1;
    for (int k = 0; k < n && !queued_.empty(); ++k) produce();
    if (done_.empty()) return 0;  // no buffer queued: the sensor has nowhere to write
    revents = POLLIN;
    return 1;
  }
  void sleepMs(int ms) override { backoffTotalMs += ms; }

  int ioctl(int fd, unsigned long req, void* arg) override {
    if (fd != kFd || openFds == 0) return errno = EBADF, -1;
    if (unplugged) return errno = ENODEV, -1;
    switch (req) {
      case VIDIOC_QUERYCAP: {
        auto* c = static_cast<v4l2_capability*>(arg);
        std::memset(c, 0, sizeof *c);
        std::strncpy(reinterpret_cast<char*>(c->driver), "fake", sizeof c->driver - 1);
        std::strncpy(reinterpret_cast<char*>(c->card), card.c_str(), sizeof c->card - 1);
        c->device_caps = caps;
        c->capabilities = caps | V4L2_CAP_DEVICE_CAPS;
        return 0;
      }
      case VIDIOC_S_INPUT: {
        const int in = *static_cast<int*>(arg);
        if (in < 0 || in >= inputs) return errno = EINVAL, -1;
        input = in;
        return 0;
      }
      case VIDIOC_ENUM_FMT: {
        auto* d = static_cast<v4l2_fmtdesc*>(arg);
        if (d->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || d->index >= formats.size()) return errno = EINVAL, -1;
        d->pixelformat = formats[d->index];
        return 0;
      }
      case VIDIOC_S_FMT: {
        if (streaming_ || !bufs_.empty()) return errno = EBUSY, -1;
        auto& p = static_cast<v4l2_format*>(arg)->fmt.pix;
        bool known = false;
        for (uint32_t f : formats) known |= f == p.pixelformat;
        if (!known) p.pixelformat = formats[0];  // drivers substitute a format they have
        // The nearest size (by area difference), as drivers with discrete sizes do.
        long best = -1;
        std::pair<int, int> pick = sizes[0];
        for (auto s : sizes) {
          const long d = std::labs(static_cast<long>(s.first) * s.second - static_cast<long>(p.width) * p.height);
          if (best < 0 || d < best) best = d, pick = s;
        }
        p.width = static_cast<uint32_t>(pick.first);
        p.height = static_cast<uint32_t>(pick.second);
        p.field = V4L2_FIELD_NONE;
        const uint32_t bpp = p.pixelformat == V4L2_PIX_FMT_YUYV ? 2 : 1;
        const long row = static_cast<long>(p.width * bpp) + padding;  // a negative padding: rows too short
        p.bytesperline = p.pixelformat == V4L2_PIX_FMT_MJPEG ? 0 : static_cast<uint32_t>(std::max(0L, row));
        p.sizeimage = p.pixelformat == V4L2_PIX_FMT_MJPEG  ? p.width * p.height * 2
                      : p.pixelformat == V4L2_PIX_FMT_NV12 ? p.bytesperline * p.height * 3 / 2
                                                           : p.bytesperline * p.height;
        fmt_ = p;
        return 0;
      }
      case VIDIOC_G_PARM:
      case VIDIOC_S_PARM: {
        auto* s = static_cast<v4l2_streamparm*>(arg);
        s->parm.capture.capability = V4L2_CAP_TIMEPERFRAME;
        if (req == VIDIOC_S_PARM) tpf_ = s->parm.capture.timeperframe;
        s->parm.capture.timeperframe = tpf_;
        if (req == VIDIOC_S_PARM && reportedInterval.numerator > 0) s->parm.capture.timeperframe = reportedInterval;
        return 0;
      }
      case VIDIOC_REQBUFS: {
        auto* r = static_cast<v4l2_requestbuffers*>(arg);
        if (streaming_ || mapped > 0) return errno = EBUSY, -1;
        freeBuffers();
        r->count = std::min<uint32_t>(r->count, 8);
        for (uint32_t i = 0; i < r->count; ++i)
          bufs_.push_back(Buf{std::vector<uint8_t>(fmt_.sizeimage), false, 0, 0, false, {}});
        return 0;
      }
      case VIDIOC_QUERYBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        if (b->index >= bufs_.size()) return errno = EINVAL, -1;
        b->length = static_cast<uint32_t>(bufs_[b->index].data.size());
        b->m.offset = b->index * kPage;
        return 0;
      }
      case VIDIOC_QBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        if (b->index >= bufs_.size() || bufs_[b->index].queued) return errno = EINVAL, -1;
        bufs_[b->index].queued = true;
        queued_.push_back(b->index);
        return 0;
      }
      case VIDIOC_DQBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        auto f = faults.find(pendingFrame());
        if (f != faults.end() && f->second == Fault::DqbufEintr && !consumed(f->first + kDqTag)) {
          markConsumed(f->first + kDqTag);
          return errno = EINTR, -1;
        }
        if (spurious_) {
          spurious_ = false;
          return errno = EAGAIN, -1;
        }
        if (done_.empty()) return errno = EAGAIN, -1;
        const uint32_t i = done_.front();
        done_.pop_front();
        Buf& buf = bufs_[i];
        buf.queued = false;
        std::memset(b, 0, sizeof *b);
        b->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        b->memory = V4L2_MEMORY_MMAP;
        b->index = i;
        if (f != faults.end() && f->second == Fault::BadIndex) b->index = static_cast<uint32_t>(bufs_.size()) + i;
        b->bytesused = buf.bytesused;
        b->sequence = static_cast<uint32_t>(buf.frame);
        b->flags = timestampFlags | (buf.error ? V4L2_BUF_FLAG_ERROR : 0);
        b->timestamp = buf.stamp;
        if (!buf.error) lastDelivered = static_cast<int64_t>(buf.frame);
        return 0;
      }
      case VIDIOC_STREAMON:
        if (queued_.empty() && bufs_.empty()) return errno = EINVAL, -1;
        streaming_ = true;
        return 0;
      case VIDIOC_STREAMOFF:
        streaming_ = false;
        queued_.clear();
        done_.clear();
        for (Buf& b : bufs_) b.queued = false;
        return 0;
      default:
        return errno = ENOTTY, -1;
    }
  }

  // The bytes frame n has in the negotiated format (what the sensor writes).
  std::vector<uint8_t> frameBytes(uint64_t n) const {
    if (fmt_.pixelformat == V4L2_PIX_FMT_MJPEG) return jpegs.at(n % jpegs.size());
    std::vector<uint8_t> out(fmt_.sizeimage);
    fill(n, out.data());
    return out;
  }
  // Writes frame n into `out` (sizeimage bytes; not MJPEG) without allocating.
  void fill(uint64_t n, uint8_t* out) const {
    const int w = static_cast<int>(fmt_.width), h = static_cast<int>(fmt_.height),
              bpl = static_cast<int>(fmt_.bytesperline);
    if (blankFrames) return;
    std::memset(out, 0xEE, fmt_.sizeimage);  // padding bytes are garbage
    // Within sizeimage even when a driver's rows are shorter than the picture (the fuzzer's).
    const auto put = [&](long i, uint8_t v) {
      if (i >= 0 && static_cast<unsigned long>(i) < fmt_.sizeimage) out[i] = v;
    };
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const uint8_t l = luma(n, x, y);
        if (fmt_.pixelformat == V4L2_PIX_FMT_YUYV) {
          put(static_cast<long>(y) * bpl + 2 * x, l);
          put(static_cast<long>(y) * bpl + 2 * x + 1, static_cast<uint8_t>(255 - l));  // U / V
        } else {
          put(static_cast<long>(y) * bpl + x, l);
        }
      }
    if (fmt_.pixelformat == V4L2_PIX_FMT_NV12)
      for (int y = 0; y < h / 2; ++y)
        for (int x = 0; x < w; ++x) put(static_cast<long>(h + y) * bpl + x, static_cast<uint8_t>(x ^ y));
  }
  const v4l2_pix_format& format() const { return fmt_; }

 private:
  static constexpr int kFd = 42;
  static constexpr uint32_t kPage = 1u << 22;
  static constexpr uint64_t kDqTag = 1ull << 40;
  struct Buf {
    std::vector<uint8_t> data;
    bool queued;
    uint64_t frame;
    uint32_t bytesused;
    bool error;
    timeval stamp{};
  };
  uint64_t pendingFrame() const { return done_.empty() ? produced : bufs_[done_.front()].frame; }
  void produce() {
    const uint32_t i = queued_.front();
    queued_.pop_front();
    Buf& b = bufs_[i];
    if (fmt_.pixelformat == V4L2_PIX_FMT_MJPEG) {
      const std::vector<uint8_t>& jpg = jpegs.at(produced % jpegs.size());
      if (!jpg.empty() && !b.data.empty()) std::memcpy(b.data.data(), jpg.data(), std::min(jpg.size(), b.data.size()));
      b.bytesused = static_cast<uint32_t>(std::min(jpg.size(), b.data.size()));
    } else {
      fill(produced, b.data.data());
      b.bytesused = fmt_.sizeimage;
    }
    if (auto u = bytesusedOf.find(produced); u != bytesusedOf.end()) b.bytesused = u->second;
    if (auto t = timestampOf.find(produced); t != timestampOf.end()) {
      b.stamp = t->second;
    } else {
      timespec now{};
      clock_gettime(CLOCK_MONOTONIC, &now);
      b.stamp.tv_sec = now.tv_sec;
      b.stamp.tv_usec = now.tv_nsec / 1000;
    }
    b.frame = produced;
    auto f = faults.find(produced);
    b.error = f != faults.end() && f->second == Fault::ErrorFlag;
    done_.push_back(i);
    ++produced;
  }
  void unplug() {
    unplugged = true;
    failedOpensLeft_ = failedOpensAfterUnplug;
    streaming_ = false;
    queued_.clear();
    done_.clear();
  }
  void replug() { unplugged = false; }
  void freeBuffers() {
    bufs_.clear();
    queued_.clear();
    done_.clear();
  }
  // Faults fire once; the list is reserved so that the fake does not allocate per frame.
  bool consumed(uint64_t k) const { return std::find(used_.begin(), used_.end(), k) != used_.end(); }
  void markConsumed(uint64_t k) { used_.push_back(k); }

  v4l2_pix_format fmt_{};
  v4l2_fract tpf_{1, 30};
  std::vector<Buf> bufs_;
  // Buffer queues as rings (a std::deque would allocate as it cycles, which the test counts).
  struct Ring {
    uint32_t v[16] = {};
    size_t head = 0, n = 0;
    bool empty() const { return n == 0; }
    uint32_t front() const { return v[head]; }
    void pop_front() { head = (head + 1) % 16, --n; }
    void push_back(uint32_t x) { v[(head + n++) % 16] = x; }
    void clear() { head = n = 0; }
  };
  Ring queued_, done_;
  std::vector<uint64_t> used_;
  bool streaming_ = false, spurious_ = false;
  int failedOpensLeft_ = 0;
};

}  // namespace eriface::test
