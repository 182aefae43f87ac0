// V4L2 capture: the sequence of v4l2-ctl / ustreamer, with every failure named.
#include "camera/v4l2_source.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace eriface {
namespace {

template <typename T>
void zero(T& v) {
  std::memset(&v, 0, sizeof v);
}

std::string fourcc(uint32_t f) {
  std::string s(4, ' ');
  for (int i = 0; i < 4; ++i) s[static_cast<size_t>(i)] = static_cast<char>((f >> (8 * i)) & 0xFF);
  return s;
}

uint32_t v4l2Of(CameraFormat f) {
  switch (f) {
    case CameraFormat::Grey:
      return V4L2_PIX_FMT_GREY;
    case CameraFormat::Yuyv:
      return V4L2_PIX_FMT_YUYV;
    case CameraFormat::Nv12:
      return V4L2_PIX_FMT_NV12;
    case CameraFormat::Mjpeg:
      return V4L2_PIX_FMT_MJPEG;
  }
  return 0;
}

}  // namespace

V4l2Source::V4l2Source(const V4l2Options& o, V4l2Io& io) : opt_(o), io_(io) {
  const std::string err = start();
  if (!err.empty()) throw SourceError("v4l2:" + opt_.device + ": " + err);
  outW_ = camW_ / scale_;
  outH_ = camH_ / scale_;
}

V4l2Source::~V4l2Source() { stop(); }

std::string V4l2Source::describe() const {
  std::string s = "v4l2:" + opt_.device + " (" + card_ + ", " + cameraFormatName(format_) + " " +
                  std::to_string(camW_) + "x" + std::to_string(camH_);
  if (scale_ > 1) s += " scaled 1/" + std::to_string(scale_);
  return s + ", " + std::to_string(static_cast<int>(fps_ + 0.5)) + " fps)";
}

int V4l2Source::xioctlRetry(unsigned long req, void* arg) {
  while (true) {
    const int r = io_.ioctl(fd_, req, arg);
    if (r >= 0 || errno != EINTR) return r;
    counters_.interrupted.fetch_add(1, std::memory_order_relaxed);  // a signal: the only retry
  }
}

std::string V4l2Source::start() {
  fd_ = io_.open(opt_.device.c_str(), O_RDWR | O_NONBLOCK);
  if (fd_ < 0) {
    const int e = errno;
    if (e == ENOENT || e == ENODEV || e == ENXIO)
      return "no such device; is the camera plugged in? (ls /dev/video*; v4l2-ctl --list-devices)";
    if (e == EACCES || e == EPERM)
      return "permission denied; the user needs the group video (the service has SupplementaryGroups=video)";
    if (e == EBUSY) return "the camera is busy; another program is using it";
    return std::string("cannot open: ") + std::strerror(e);
  }
  auto fail = [&](std::string m) {
    stop();
    return m;
  };
  v4l2_capability cap;
  zero(cap);
  if (xioctlRetry(VIDIOC_QUERYCAP, &cap) < 0)
    return fail("not a V4L2 device (VIDIOC_QUERYCAP: " + std::string(std::strerror(errno)) + ")");
  card_ = reinterpret_cast<const char*>(cap.card);
  const uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  if (!(caps & V4L2_CAP_VIDEO_CAPTURE))
    return fail("'" + card_ + "' is not a video capture node (an output or metadata node? try the next /dev/video*)");
  if (!(caps & V4L2_CAP_STREAMING)) return fail("'" + card_ + "' does not support streaming I/O");
  if (opt_.input >= 0) {
    int in = opt_.input;
    if (xioctlRetry(VIDIOC_S_INPUT, &in) < 0)
      return fail("'" + card_ + "' has no input " + std::to_string(opt_.input) + " (v4l2-ctl --list-inputs)");
  }

  // The formats on offer; ours in order of preference (luma first, MJPEG only if nothing else).
  std::vector<uint32_t> offered;
  for (uint32_t i = 0; i < 64; ++i) {
    v4l2_fmtdesc d;
    zero(d);
    d.index = i;
    d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (xioctlRetry(VIDIOC_ENUM_FMT, &d) < 0) break;
    offered.push_back(d.pixelformat);
  }
  bool found = false;
  for (CameraFormat f : {CameraFormat::Grey, CameraFormat::Yuyv, CameraFormat::Nv12, CameraFormat::Mjpeg})
    if (std::find(offered.begin(), offered.end(), v4l2Of(f)) != offered.end()) {
      format_ = f;
      found = true;
      break;
    }
  if (!found) {
    std::string list;
    for (uint32_t f : offered) list += (list.empty() ? "" : ", ") + fourcc(f);
    return fail("'" + card_ + "' offers none of GREY, YUYV, NV12, MJPG (it offers " +
                (list.empty() ? "nothing" : list) + ")");
  }
  v4l2_format fmt;
  zero(fmt);
  fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  fmt.fmt.pix.width = static_cast<uint32_t>(opt_.width);
  fmt.fmt.pix.height = static_cast<uint32_t>(opt_.height);
  fmt.fmt.pix.pixelformat = v4l2Of(format_);
  fmt.fmt.pix.field = V4L2_FIELD_NONE;
  if (xioctlRetry(VIDIOC_S_FMT, &fmt) < 0)
    return fail("VIDIOC_S_FMT " + fourcc(v4l2Of(format_)) + ": " + std::strerror(errno));
  if (fmt.fmt.pix.pixelformat != v4l2Of(format_))
    return fail("the driver changed the format to " + fourcc(fmt.fmt.pix.pixelformat));
  const int w = static_cast<int>(fmt.fmt.pix.width), h = static_cast<int>(fmt.fmt.pix.height);
  if (w < 64 || h < 48 || w > 8192 || h > 8192)
    return fail("unusable frame size " + std::to_string(w) + "x" + std::to_string(h));
  if (camW_ && (w != camW_ || h != camH_)) return fail("came back with another frame size");
  camW_ = w;
  camH_ = h;
  stride_ = static_cast<int>(fmt.fmt.pix.bytesperline);
  if (stride_ == 0) stride_ = format_ == CameraFormat::Yuyv ? 2 * w : w;
  // An integer box down-scale when the nearest size is a multiple of the wanted one.
  scale_ = std::max(1, std::min(w / std::max(1, opt_.width), h / std::max(1, opt_.height)));
  if (scale_ > 1 && full_.size() != static_cast<size_t>(w) * static_cast<size_t>(h))
    full_.assign(static_cast<size_t>(w) * static_cast<size_t>(h), 0);
  if (format_ == CameraFormat::Mjpeg && !jpeg_) jpeg_ = std::make_unique<MjpegDecoder>();

  v4l2_streamparm parm;
  zero(parm);
  parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  fps_ = opt_.fps;
  if (xioctlRetry(VIDIOC_G_PARM, &parm) == 0 && (parm.parm.capture.capability & V4L2_CAP_TIMEPERFRAME)) {
    parm.parm.capture.timeperframe.numerator = 1000;
    parm.parm.capture.timeperframe.denominator = static_cast<uint32_t>(opt_.fps * 1000 + 0.5);
    // The rate the driver settled on, if it is one a camera has (a driver that reports a
    // zero or absurd interval is taken at the rate asked for).
    if (xioctlRetry(VIDIOC_S_PARM, &parm) == 0 && parm.parm.capture.timeperframe.numerator > 0) {
      const double r =
          static_cast<double>(parm.parm.capture.timeperframe.denominator) / parm.parm.capture.timeperframe.numerator;
      if (r >= 0.5 && r <= 1000) fps_ = r;
    }
  }

  v4l2_requestbuffers req;
  zero(req);
  req.count = static_cast<uint32_t>(opt_.buffers);
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (xioctlRetry(VIDIOC_REQBUFS, &req) < 0) return fail(std::string("VIDIOC_REQBUFS: ") + std::strerror(errno));
  if (req.count < 2) return fail("the driver gave " + std::to_string(req.count) + " buffers (2 needed)");
  buffers_.assign(req.count, Buffer{});
  for (uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer b;
    zero(b);
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (xioctlRetry(VIDIOC_QUERYBUF, &b) < 0) return fail(std::string("VIDIOC_QUERYBUF: ") + std::strerror(errno));
    void* p = io_.mmap(b.length, fd_, static_cast<off_t>(b.m.offset));
    if (p == MAP_FAILED) return fail(std::string("mmap of a capture buffer: ") + std::strerror(errno));
    buffers_[i] = {p, b.length};
    if (!queue(i)) return fail(std::string("VIDIOC_QBUF: ") + std::strerror(errno));
  }
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (xioctlRetry(VIDIOC_STREAMON, &type) < 0) return fail(std::string("VIDIOC_STREAMON: ") + std::strerror(errno));
  streaming_ = true;
  silent_ = 0;
  return "";
}

void V4l2Source::stop() {
  if (fd_ < 0) return;
  if (streaming_) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    xioctlRetry(VIDIOC_STREAMOFF, &type);  // fails harmlessly on an unplugged camera
    streaming_ = false;
  }
  for (Buffer& b : buffers_)
    if (b.data) io_.munmap(b.data, b.length);
  buffers_.clear();  // keeps its capacity: a reopen does not allocate again
  io_.close(fd_);
  fd_ = -1;
}

bool V4l2Source::queue(uint32_t index) {
  v4l2_buffer b;
  zero(b);
  b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  b.memory = V4L2_MEMORY_MMAP;
  b.index = index;
  return xioctlRetry(VIDIOC_QBUF, &b) == 0;
}

ReadStatus V4l2Source::lose(const char* reason) {
  stop();
  lostReason_ = reason;
  counters_.losses.fetch_add(1, std::memory_order_relaxed);
  backoffMs_ = opt_.backoffMs;
  return ReadStatus::Lost;
}

bool V4l2Source::convert(const v4l2_buffer& b, GreyFrame& out) {
  const Buffer& buf = buffers_[b.index];
  const auto* src = static_cast<const uint8_t*>(buf.data);
  const size_t bytes = std::min<size_t>(b.bytesused, buf.length);
  uint8_t* dst = scale_ > 1 ? full_.data() : out.pixels.data();
  bool ok = false;
  switch (format_) {
    case CameraFormat::Grey:
      ok = greyToGrey(src, bytes, camW_, camH_, stride_, dst);
      break;
    case CameraFormat::Yuyv:
      ok = yuyvToGrey(src, bytes, camW_, camH_, stride_, dst);
      break;
    case CameraFormat::Nv12:
      ok = nv12ToGrey(src, bytes, camW_, camH_, stride_, dst);
      break;
    case CameraFormat::Mjpeg:
      ok = jpeg_->decode(src, bytes, camW_, camH_, dst);
      break;
  }
  if (ok && scale_ > 1) boxDownscale(full_.data(), camW_, camH_, scale_, out.pixels.data());
  return ok;
}

int64_t V4l2Source::captureTime(const v4l2_buffer& b) {
  // The driver's stamp when it is CLOCK_MONOTONIC (vb2 stamps it at the end of the
  // exposure), so the latency counts the time the frame waited in the queue. A stamp from
  // another clock, malformed, in the future, more than a second old or before the last
  // frame's is a driver's fault: the time of the dequeue then stands in, so the smoothing
  // never sees time run backwards.
  const int64_t now = monotonicNs();
  const bool mono = (b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
  int64_t t = now;
  if (mono && b.timestamp.tv_sec > 0 && b.timestamp.tv_sec < (int64_t{1} << 32) && b.timestamp.tv_usec >= 0 &&
      b.timestamp.tv_usec < 1000000) {
    const int64_t stamp =
        static_cast<int64_t>(b.timestamp.tv_sec) * 1000000000 + static_cast<int64_t>(b.timestamp.tv_usec) * 1000;
    if (stamp <= now && now - stamp < 1000000000) t = stamp;
  }
  if (t < lastCaptureNs_) t = now;  // now is past every earlier frame's time
  lastCaptureNs_ = t;
  return t;
}

ReadStatus V4l2Source::read(GreyFrame& out) {
  // Wake-ups that gave no frame to show (buffers flagged or undecodable, a ready poll with
  // nothing to dequeue): a driver that only does that would keep this loop, and the capture
  // thread with it, from ever returning; after a bound it is a lost camera, reopened.
  int fruitless = 0;
  const auto useless = [&] { return ++fruitless >= opt_.unusableWakes; };
  while (true) {
    if (fd_ < 0) {  // lost: one reopen attempt per call, after the back-off
      io_.sleepMs(backoffMs_);
      backoffMs_ = std::min(opt_.maxBackoffMs, backoffMs_ * 2);
      const std::string err = start();
      if (!err.empty()) {
        lostReason_ = "camera not back yet";
        return ReadStatus::Lost;
      }
      counters_.reopens.fetch_add(1, std::memory_order_relaxed);
    }
    short revents = 0;
    const int pr = io_.poll(fd_, POLLIN, opt_.pollTimeoutMs, revents);
    if (pr < 0) {
      if (errno == EINTR) {
        counters_.interrupted.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      return lose("poll failed");
    }
    if (pr == 0) {
      counters_.timeouts.fetch_add(1, std::memory_order_relaxed);
      if (++silent_ >= opt_.silentPolls) return lose("no frames (camera silent)");
      continue;
    }
    if (revents & (POLLERR | POLLHUP | POLLNVAL)) return lose("device error (unplugged?)");
    silent_ = 0;
    // Drain every ready buffer and keep the newest: the pipeline wants the present, not a queue.
    v4l2_buffer newest;
    bool have = false, flagged = false;
    while (true) {
      v4l2_buffer b;
      zero(b);
      b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      b.memory = V4L2_MEMORY_MMAP;
      if (io_.ioctl(fd_, VIDIOC_DQBUF, &b) < 0) {
        if (errno == EINTR) {
          counters_.interrupted.fetch_add(1, std::memory_order_relaxed);
          continue;
        }
        if (errno == EAGAIN) {
          counters_.notReady.fetch_add(1, std::memory_order_relaxed);
          break;
        }
        return lose(errno == ENODEV ? "device gone (ENODEV)" : "VIDIOC_DQBUF failed");
      }
      if (b.index >= buffers_.size()) return lose("the driver returned a bad buffer index");
      if (b.flags & V4L2_BUF_FLAG_ERROR) {
        counters_.errorBuffers.fetch_add(1, std::memory_order_relaxed);
        if (!queue(b.index)) return lose("VIDIOC_QBUF failed");
        if (useless()) return lose("only unusable frames (flagged as errors)");
        flagged = true;
        continue;
      }
      if (have) {
        counters_.replaced.fetch_add(1, std::memory_order_relaxed);
        if (!queue(newest.index)) return lose("VIDIOC_QBUF failed");
      }
      newest = b;
      have = true;
    }
    if (!have) {
      if (!flagged && useless()) return lose("ready but no frame to dequeue");
      continue;
    }
    const bool ok = convert(newest, out);
    if (!queue(newest.index)) return lose("VIDIOC_QBUF failed");
    if (!ok) {
      counters_.errorBuffers.fetch_add(1, std::memory_order_relaxed);
      if (useless()) return lose("only unusable frames (corrupt or short)");
      continue;
    }
    out.width = outW_;
    out.height = outH_;
    out.sequence = sequence_++;
    out.truthIndex = -1;
    out.captureNs = captureTime(newest);
    out.timeNs = out.captureNs;
    counters_.frames.fetch_add(1, std::memory_order_relaxed);
    return ReadStatus::Frame;
  }
}

}  // namespace eriface
