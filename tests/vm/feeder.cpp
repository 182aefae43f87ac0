// eriface-vm-feeder: puts frames of an `eriface synth` video into vivid's video output so
// that vivid's loopback hands them to the service on the capture device (the kiosk VM test).
//
//   eriface-vm-feeder setup CAPTURE OUTPUT
//       vivid's HDMI input and output, 1280x720p24 on both, loopback on, no OSD text.
//   eriface-vm-feeder play CAPTURE OUTPUT VIDEO COMMANDS LOG
//       reads lines from COMMANDS (a FIFO): "show N LABEL" puts frame N of VIDEO on the
//       output until the next one; "quit" ends. LOG gets "<CLOCK_MONOTONIC ns> N LABEL" for
//       every frame put out, so the test can line the service's estimates up with them.
//
// vivid keeps showing the last queued output buffer until another is queued ("only dequeue
// if there is at least one more pending"), so a frame is written once and held for free.
// The output takes the capture's pixel format (vivid loops only equal formats); the 4:3
// synthetic frame is scaled to the height and centred, the sides filled with its edge.
#include <fcntl.h>
#include <linux/v4l2-dv-timings.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

[[noreturn]] void fail(const std::string& what) {
  throw std::runtime_error(what + (errno ? std::string(": ") + std::strerror(errno) : std::string()));
}

int xioctl(int fd, unsigned long req, void* arg) {
  int r;
  do r = ioctl(fd, req, arg);
  while (r < 0 && errno == EINTR);
  return r;
}

int openDevice(const std::string& path) {
  const int fd = open(path.c_str(), O_RDWR | O_CLOEXEC);
  if (fd < 0) fail("cannot open " + path);
  return fd;
}

// A vivid control by its name ("Loop Video", "OSD Text Mode"): the IDs are private to vivid.
void setControlByName(int fd, const char* name, int value) {
  v4l2_queryctrl q{};
  q.id = V4L2_CTRL_FLAG_NEXT_CTRL;
  while (xioctl(fd, VIDIOC_QUERYCTRL, &q) == 0) {
    if (std::strcmp(reinterpret_cast<const char*>(q.name), name) == 0) {
      v4l2_control c{};
      c.id = q.id;
      c.value = value;
      if (xioctl(fd, VIDIOC_S_CTRL, &c) < 0) fail(std::string("VIDIOC_S_CTRL ") + name);
      return;
    }
    q.id |= V4L2_CTRL_FLAG_NEXT_CTRL;
  }
  errno = 0;
  fail(std::string("no control \"") + name + "\" (is this vivid?)");
}

int findPort(int fd, bool output, const char* name) {
  for (unsigned i = 0;; ++i) {
    if (output) {
      v4l2_output o{};
      o.index = i;
      if (xioctl(fd, VIDIOC_ENUMOUTPUT, &o) < 0) break;
      if (std::strstr(reinterpret_cast<const char*>(o.name), name)) return static_cast<int>(i);
    } else {
      v4l2_input in{};
      in.index = i;
      if (xioctl(fd, VIDIOC_ENUMINPUT, &in) < 0) break;
      if (std::strstr(reinterpret_cast<const char*>(in.name), name)) return static_cast<int>(i);
    }
  }
  errno = 0;
  fail(std::string("no ") + (output ? "output" : "input") + " named " + name);
}

void setup(const std::string& capPath, const std::string& outPath) {
  const int cap = openDevice(capPath), out = openDevice(outPath);
  int in = findPort(cap, false, "HDMI"), o = findPort(out, true, "HDMI"), current = -1;
  // After a replug the service may have reopened (and selected the input) first: then the
  // input may not change while it streams, and need not.
  if (xioctl(cap, VIDIOC_G_INPUT, &current) < 0 || current != in)
    if (xioctl(cap, VIDIOC_S_INPUT, &in) < 0) fail(capPath + ": VIDIOC_S_INPUT");
  if (xioctl(out, VIDIOC_S_OUTPUT, &o) < 0) fail(outPath + ": VIDIOC_S_OUTPUT");
  // 24 frames a second, the product's rate, instead of vivid's default 720p60: under
  // software emulation every captured frame costs the guest a 1280x720 copy.
  // When the service already streams (after a replug it may reopen first), the timings
  // stay vivid's default on both sides: still the same size, so the loop still works.
  v4l2_dv_timings t = V4L2_DV_BT_CEA_1280X720P24;
  if (xioctl(cap, VIDIOC_S_DV_TIMINGS, &t) == 0) {
    t = V4L2_DV_BT_CEA_1280X720P24;
    if (xioctl(out, VIDIOC_S_DV_TIMINGS, &t) < 0) fail(outPath + ": VIDIOC_S_DV_TIMINGS 1280x720p24");
  } else if (errno == EBUSY) {
    std::fprintf(stderr, "eriface-vm-feeder: %s is streaming; its timings stay as they are\n", capPath.c_str());
  } else {
    fail(capPath + ": VIDIOC_S_DV_TIMINGS 1280x720p24");
  }
  setControlByName(cap, "Loop Video", 1);
  setControlByName(cap, "OSD Text Mode", 2);  // 2: no text over the picture
  close(cap);
  close(out);
}

int64_t monotonicNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

// One synthetic frame as the capture format wants it: GREY or YUYV, width x height.
void fill(const cv::Mat& bgr, uint32_t fourcc, int width, int height, uint32_t stride, uint8_t* dst) {
  cv::Mat scaled;
  const double s = static_cast<double>(height) / bgr.rows;
  cv::resize(bgr, scaled, cv::Size(static_cast<int>(bgr.cols * s + 0.5), height), 0, 0, cv::INTER_LINEAR);
  if (scaled.cols > width) scaled = scaled(cv::Rect((scaled.cols - width) / 2, 0, width, height)).clone();
  cv::Mat framed;
  const int left = (width - scaled.cols) / 2;
  cv::copyMakeBorder(scaled, framed, 0, 0, left, width - scaled.cols - left, cv::BORDER_REPLICATE);
  if (fourcc == V4L2_PIX_FMT_GREY) {
    cv::Mat grey;
    cv::cvtColor(framed, grey, cv::COLOR_BGR2GRAY);
    for (int y = 0; y < height; ++y) std::memcpy(dst + y * stride, grey.ptr(y), static_cast<size_t>(width));
    return;
  }
  cv::Mat yuv;
  cv::cvtColor(framed, yuv, cv::COLOR_BGR2YUV);
  for (int y = 0; y < height; ++y) {
    const uint8_t* p = yuv.ptr(y);
    uint8_t* d = dst + y * stride;
    for (int x = 0; x + 1 < width; x += 2, p += 6, d += 4) {
      d[0] = p[0];
      d[1] = static_cast<uint8_t>((p[1] + p[4] + 1) / 2);
      d[2] = p[3];
      d[3] = static_cast<uint8_t>((p[2] + p[5] + 1) / 2);
    }
  }
}

void play(const std::string& capPath, const std::string& outPath, const std::string& videoPath,
          const std::string& commandsPath, const std::string& logPath) {
  cv::VideoCapture video(videoPath);
  if (!video.isOpened()) {
    errno = 0;
    fail(videoPath + ": cannot read the video");
  }
  std::vector<cv::Mat> frames;
  for (cv::Mat f; video.read(f);) frames.push_back(f.clone());
  if (frames.empty()) {
    errno = 0;
    fail(videoPath + ": no frames");
  }
  // The capture side's format, as the service set it.
  const int cap = openDevice(capPath);
  v4l2_format cf{};
  cf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (xioctl(cap, VIDIOC_G_FMT, &cf) < 0) fail(capPath + ": VIDIOC_G_FMT");
  close(cap);
  const uint32_t fourcc = cf.fmt.pix.pixelformat;
  if (fourcc != V4L2_PIX_FMT_GREY && fourcc != V4L2_PIX_FMT_YUYV) {
    errno = 0;
    fail(capPath + ": the capture format is neither GREY nor YUYV");
  }
  const int out = openDevice(outPath);
  int o = findPort(out, true, "HDMI");
  if (xioctl(out, VIDIOC_S_OUTPUT, &o) < 0) fail(outPath + ": VIDIOC_S_OUTPUT");
  v4l2_format of{};
  of.type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
  of.fmt.pix.width = cf.fmt.pix.width;
  of.fmt.pix.height = cf.fmt.pix.height;
  of.fmt.pix.pixelformat = fourcc;
  of.fmt.pix.field = cf.fmt.pix.field;
  if (xioctl(out, VIDIOC_S_FMT, &of) < 0) fail(outPath + ": VIDIOC_S_FMT");
  if (of.fmt.pix.pixelformat != fourcc || of.fmt.pix.width != cf.fmt.pix.width ||
      of.fmt.pix.height != cf.fmt.pix.height) {
    errno = 0;
    fail(outPath + ": the output does not take the capture's format");
  }
  v4l2_requestbuffers rb{};
  rb.count = 3;
  rb.type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
  rb.memory = V4L2_MEMORY_MMAP;
  if (xioctl(out, VIDIOC_REQBUFS, &rb) < 0 || rb.count < 2) fail(outPath + ": VIDIOC_REQBUFS");
  std::vector<uint8_t*> maps(rb.count);
  std::vector<uint32_t> lengths(rb.count);
  for (uint32_t i = 0; i < rb.count; ++i) {
    v4l2_buffer b{};
    b.type = rb.type;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (xioctl(out, VIDIOC_QUERYBUF, &b) < 0) fail(outPath + ": VIDIOC_QUERYBUF");
    void* p = mmap(nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, out, b.m.offset);
    if (p == MAP_FAILED) fail(outPath + ": mmap");
    maps[i] = static_cast<uint8_t*>(p);
    lengths[i] = b.length;
  }
  std::ifstream commands(commandsPath);
  std::ofstream log(logPath, std::ios::app);
  if (!commands) fail(commandsPath + ": cannot open");
  if (!log) fail(logPath + ": cannot open");
  uint32_t next = 0;  // buffers never queued yet, then the ones vivid gave back
  bool streaming = false;
  for (std::string line; std::getline(commands, line);) {
    std::istringstream in(line);
    std::string verb, label;
    long n = -1;
    in >> verb;
    if (verb == "quit") break;
    if (verb != "show" || !(in >> n) || n < 0) {
      std::fprintf(stderr, "eriface-vm-feeder: ignored \"%s\" (show N LABEL | quit)\n", line.c_str());
      continue;
    }
    in >> label;
    const cv::Mat& f = frames[static_cast<size_t>(n) % frames.size()];
    uint32_t index;
    if (next < rb.count) {
      index = next++;
    } else {  // wait until vivid returns one (it does once a newer one is queued)
      v4l2_buffer b{};
      b.type = rb.type;
      b.memory = V4L2_MEMORY_MMAP;
      if (xioctl(out, VIDIOC_DQBUF, &b) < 0) fail(outPath + ": VIDIOC_DQBUF");
      index = b.index;
    }
    fill(f, fourcc, static_cast<int>(of.fmt.pix.width), static_cast<int>(of.fmt.pix.height), of.fmt.pix.bytesperline,
         maps[index]);
    v4l2_buffer b{};
    b.type = rb.type;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = index;
    b.bytesused = of.fmt.pix.sizeimage;
    b.field = of.fmt.pix.field;
    if (xioctl(out, VIDIOC_QBUF, &b) < 0) fail(outPath + ": VIDIOC_QBUF");
    if (!streaming) {
      int type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
      if (xioctl(out, VIDIOC_STREAMON, &type) < 0) fail(outPath + ": VIDIOC_STREAMON");
      streaming = true;
    }
    log << monotonicNs() << ' ' << n << ' ' << (label.empty() ? "-" : label) << std::endl;
  }
  for (uint32_t i = 0; i < rb.count; ++i) munmap(maps[i], lengths[i]);
  close(out);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::string verb = argc > 1 ? argv[1] : "";
    if (verb == "setup" && argc == 4) {
      setup(argv[2], argv[3]);
      return 0;
    }
    if (verb == "play" && argc == 7) {
      play(argv[2], argv[3], argv[4], argv[5], argv[6]);
      return 0;
    }
    std::fprintf(stderr,
                 "usage: eriface-vm-feeder setup CAPTURE OUTPUT\n"
                 "       eriface-vm-feeder play CAPTURE OUTPUT VIDEO COMMANDS LOG\n");
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "eriface-vm-feeder: %s\n", e.what());
    return 1;
  }
}
