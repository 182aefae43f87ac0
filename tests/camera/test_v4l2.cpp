// V4L2 capture against a fake driver (faults, unplug and replug), and each pixel format's
// conversion against OpenCV on the same bytes.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "alloc_counter.hpp"
#include "camera/libcamera_source.hpp"
#include "camera/pixel_convert.hpp"
#include "camera/v4l2_source.hpp"
#include "fake_v4l2.hpp"

namespace eriface {
namespace {

using test::FakeV4l2;
using test::Fault;

std::vector<uint8_t> randomBytes(size_t n, uint32_t seed) {
  std::vector<uint8_t> v(n);
  uint32_t s = seed * 2654435761u + 1;
  for (auto& b : v) {
    s = s * 1664525u + 1013904223u;
    b = static_cast<uint8_t>(s >> 24);
  }
  return v;
}

// A picture with edges and gradients for the JPEG round trips: a synthetic scene in colour.
cv::Mat scene(int w, int h) {
  cv::Mat m(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      m.at<cv::Vec3b>(y, x) = {static_cast<uint8_t>(x * 255 / w), static_cast<uint8_t>(y * 255 / h), 90};
  cv::circle(m, {w / 2, h / 2}, h / 3, {200, 180, 160}, -1, cv::LINE_AA);
  cv::rectangle(m, {w / 5, h / 5}, {w / 3, h / 2}, {20, 40, 230}, 3);
  cv::putText(m, "eriface", {w / 8, h - 20}, cv::FONT_HERSHEY_SIMPLEX, 1.0, {255, 255, 255}, 2);
  return m;
}

TEST(PixelConvert, YuyvMatchesOpenCv) {
  const int w = 320, h = 240;
  for (int pad : {0, 64}) {
    const int stride = 2 * w + pad;
    auto bytes = randomBytes(static_cast<size_t>(stride) * h, 1 + static_cast<uint32_t>(pad));
    std::vector<uint8_t> ours(static_cast<size_t>(w) * h);
    ASSERT_TRUE(yuyvToGrey(bytes.data(), bytes.size(), w, h, stride, ours.data()));
    cv::Mat src(h, w, CV_8UC2, bytes.data(), static_cast<size_t>(stride)), ref;
    cv::cvtColor(src, ref, cv::COLOR_YUV2GRAY_YUYV);
    EXPECT_EQ(cv::norm(ref, cv::Mat(h, w, CV_8UC1, ours.data()), cv::NORM_INF), 0) << "padding " << pad;
  }
}

TEST(PixelConvert, Nv12MatchesOpenCv) {
  const int w = 320, h = 240;
  auto bytes = randomBytes(static_cast<size_t>(w) * h * 3 / 2, 7);
  std::vector<uint8_t> ours(static_cast<size_t>(w) * h);
  ASSERT_TRUE(nv12ToGrey(bytes.data(), bytes.size(), w, h, w, ours.data()));
  cv::Mat src(h * 3 / 2, w, CV_8UC1, bytes.data()), ref;
  cv::cvtColor(src, ref, cv::COLOR_YUV2GRAY_NV12);
  EXPECT_EQ(cv::norm(ref, cv::Mat(h, w, CV_8UC1, ours.data()), cv::NORM_INF), 0);
  EXPECT_FALSE(nv12ToGrey(bytes.data(), static_cast<size_t>(w) * h, w, h, w, ours.data())) << "no chroma plane";
}

TEST(PixelConvert, GreyWithStrideMatchesOpenCv) {
  const int w = 320, h = 240, stride = 384;
  auto bytes = randomBytes(static_cast<size_t>(stride) * h, 9);
  std::vector<uint8_t> ours(static_cast<size_t>(w) * h);
  ASSERT_TRUE(greyToGrey(bytes.data(), bytes.size(), w, h, stride, ours.data()));
  cv::Mat src(h, w, CV_8UC1, bytes.data(), static_cast<size_t>(stride));
  EXPECT_EQ(cv::norm(src, cv::Mat(h, w, CV_8UC1, ours.data()), cv::NORM_INF), 0);
  EXPECT_FALSE(greyToGrey(bytes.data(), bytes.size() - 1000, w, h, stride, ours.data())) << "truncated";
}

TEST(PixelConvert, MjpegMatchesOpenCvImdecode) {
  MjpegDecoder dec;
  for (int quality : {50, 90}) {
    std::vector<uint8_t> jpg;
    cv::imencode(".jpg", scene(320, 240), jpg, {cv::IMWRITE_JPEG_QUALITY, quality});
    std::vector<uint8_t> ours(320 * 240);
    ASSERT_TRUE(dec.decode(jpg.data(), jpg.size(), 320, 240, ours.data())) << dec.lastError();
    const cv::Mat ref = cv::imdecode(jpg, cv::IMREAD_GRAYSCALE);
    EXPECT_EQ(cv::norm(ref, cv::Mat(240, 320, CV_8UC1, ours.data()), cv::NORM_INF), 0) << "quality " << quality;
    // Broken data is refused, not shown.
    EXPECT_FALSE(dec.decode(jpg.data(), 100, 320, 240, ours.data()));
    EXPECT_FALSE(dec.decode(jpg.data(), jpg.size(), 640, 480, ours.data())) << "size mismatch";
    std::vector<uint8_t> junk = randomBytes(5000, 3);
    EXPECT_FALSE(dec.decode(junk.data(), junk.size(), 320, 240, ours.data()));
  }
}

TEST(PixelConvert, BoxDownscaleMatchesInterArea) {
  auto bytes = randomBytes(640 * 480, 11);
  std::vector<uint8_t> ours(320 * 240);
  boxDownscale(bytes.data(), 640, 480, 2, ours.data());
  cv::Mat ref;
  cv::resize(cv::Mat(480, 640, CV_8UC1, bytes.data()), ref, {320, 240}, 0, 0, cv::INTER_AREA);
  EXPECT_LE(cv::norm(ref, cv::Mat(240, 320, CV_8UC1, ours.data()), cv::NORM_INF), 1);
}

GreyFrame frameFor(const FrameSource& s) {
  GreyFrame f;
  f.pixels.assign(static_cast<size_t>(s.width()) * static_cast<size_t>(s.height()), 0);
  return f;
}

bool showsFrame(const GreyFrame& f, int64_t n) {
  for (int y = 0; y < f.height; y += 7)
    for (int x = 0; x < f.width; x += 5)
      if (f.pixels[static_cast<size_t>(y * f.width + x)] != FakeV4l2::luma(static_cast<uint64_t>(n), x, y))
        return false;
  return true;
}

TEST(V4l2, ThousandFramesThroughFaultsUnplugAndReplug) {
  FakeV4l2 drv;
  drv.formats = {V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_YUYV};
  drv.padding = 32;
  for (uint64_t n : {50, 250, 251, 600, 901}) drv.faults[n] = Fault::ErrorFlag;
  for (uint64_t n : {100, 300, 777}) drv.faults[n] = Fault::PollEintr;
  for (uint64_t n : {150, 450}) drv.faults[n] = Fault::DqbufEintr;
  for (uint64_t n : {200, 400, 950}) drv.faults[n] = Fault::SpuriousWake;
  for (uint64_t n : {120, 700}) drv.faults[n] = Fault::Burst;
  drv.faults[800] = Fault::Silent;
  drv.faults[500] = Fault::Unplug;
  V4l2Options o;
  V4l2Source cam(o, drv);
  EXPECT_EQ(cam.format(), CameraFormat::Yuyv);
  EXPECT_EQ(cam.width(), 320);
  EXPECT_NEAR(cam.fps(), 24.0, 1e-9);
  GreyFrame f = frameFor(cam);
  int frames = 0, lost = 0, wrong = 0, calls = 0;
  bool sawLostThenBack = false, wasLost = false;
  uint64_t lastSeq = 0;
  size_t allocAt10 = 0, allocAt450 = 0;
  while (frames < 1000 && ++calls < 5000) {
    if (frames == 10) allocAt10 = test::allocationCount();
    if (frames == 450) allocAt450 = test::allocationCount();
    const ReadStatus r = cam.read(f);
    if (r == ReadStatus::Lost) {
      ++lost;
      wasLost = true;
      EXPECT_STRNE(cam.lostReason(), "");
      EXPECT_EQ(drv.mapped, 0) << "buffers unmapped while lost";
      EXPECT_EQ(drv.openFds, 0) << "device closed while lost";
      continue;
    }
    ASSERT_EQ(r, ReadStatus::Frame);
    if (wasLost) {
      sawLostThenBack = true;
      wasLost = false;
    }
    if (frames > 0) {
      EXPECT_EQ(f.sequence, lastSeq + 1);
    }
    lastSeq = f.sequence;
    if (!showsFrame(f, drv.lastDelivered)) ++wrong;
    ++frames;
  }
  EXPECT_EQ(frames, 1000);
  EXPECT_EQ(allocAt450, allocAt10) << "no allocation per frame (faults included, before the unplug)";
  EXPECT_EQ(wrong, 0) << "every frame is the newest good buffer, converted";
  EXPECT_TRUE(sawLostThenBack);
  const V4l2Counters& c = cam.counters();
  EXPECT_EQ(c.frames.load(), 1000u);
  EXPECT_EQ(c.losses.load(), 1u);
  EXPECT_EQ(c.reopens.load(), 1u);
  EXPECT_EQ(lost, 1 + drv.failedOpensAfterUnplug) << "one Lost for the unplug, one per failed reopen";
  EXPECT_EQ(c.errorBuffers.load(), 5u);
  EXPECT_EQ(c.replaced.load(), 4u) << "two bursts of three: two older buffers dropped each";
  EXPECT_GE(c.interrupted.load(), 5u);
  EXPECT_GE(c.notReady.load(), 3u);
  EXPECT_EQ(c.timeouts.load(), 1u) << "one silent poll is not a lost camera";
  EXPECT_EQ(drv.backoffTotalMs, 250 + 500 + 1000 + 2000) << "back-off doubles per attempt";
  // Frames resumed after the replug: the newest good frame is past the unplug.
  EXPECT_GT(drv.lastDelivered, 500);
}

TEST(V4l2, PrefersLumaFormatsAndFallsBackToMjpeg) {
  {
    FakeV4l2 drv;
    drv.formats = {V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_NV12, V4L2_PIX_FMT_GREY};
    V4l2Source cam(V4l2Options{}, drv);
    EXPECT_EQ(cam.format(), CameraFormat::Grey);
  }
  {
    FakeV4l2 drv;
    drv.formats = {V4L2_PIX_FMT_NV12};
    V4l2Source cam(V4l2Options{}, drv);
    EXPECT_EQ(cam.format(), CameraFormat::Nv12);
    GreyFrame f = frameFor(cam);
    ASSERT_EQ(cam.read(f), ReadStatus::Frame);
    EXPECT_TRUE(showsFrame(f, drv.lastDelivered));
  }
  {
    FakeV4l2 drv;
    drv.formats = {V4L2_PIX_FMT_MJPEG};
    for (int k = 0; k < 3; ++k) {
      std::vector<uint8_t> jpg;
      cv::Mat s = scene(320, 240);
      cv::circle(s, {40 + 60 * k, 60}, 20, {0, 0, 0}, -1);
      cv::imencode(".jpg", s, jpg);
      drv.jpegs.push_back(jpg);
    }
    drv.jpegs.push_back(randomBytes(3000, 5));  // one corrupt frame in four: skipped, counted
    V4l2Source cam(V4l2Options{}, drv);
    EXPECT_EQ(cam.format(), CameraFormat::Mjpeg);
    GreyFrame f = frameFor(cam);
    for (int i = 0; i < 8; ++i) {
      ASSERT_EQ(cam.read(f), ReadStatus::Frame);
      const cv::Mat ref = cv::imdecode(drv.jpegs[static_cast<size_t>(drv.lastDelivered) % 4], cv::IMREAD_GRAYSCALE);
      EXPECT_EQ(cv::norm(ref, cv::Mat(240, 320, CV_8UC1, f.pixels.data()), cv::NORM_INF), 0);
    }
    EXPECT_EQ(cam.counters().errorBuffers.load(), 2u);
  }
}

TEST(V4l2, NearestSizeAndIntegerDownscale) {
  FakeV4l2 drv;
  drv.formats = {V4L2_PIX_FMT_GREY};
  drv.sizes = {{640, 480}, {1280, 720}};
  V4l2Source cam(V4l2Options{}, drv);
  EXPECT_EQ(cam.cameraWidth(), 640);
  EXPECT_EQ(cam.width(), 320);
  EXPECT_EQ(cam.height(), 240);
  GreyFrame f = frameFor(cam);
  ASSERT_EQ(cam.read(f), ReadStatus::Frame);
  const std::vector<uint8_t> raw = drv.frameBytes(static_cast<uint64_t>(drv.lastDelivered));
  cv::Mat ref;
  cv::resize(cv::Mat(480, 640, CV_8UC1, const_cast<uint8_t*>(raw.data())), ref, {320, 240}, 0, 0, cv::INTER_AREA);
  EXPECT_LE(cv::norm(ref, cv::Mat(240, 320, CV_8UC1, f.pixels.data()), cv::NORM_INF), 1);
  EXPECT_NE(cam.describe().find("640x480 scaled 1/2"), std::string::npos) << cam.describe();
}

TEST(V4l2, ClearErrorsForMissingOrWrongDevices) {
  auto message = [](FakeV4l2& drv, const std::string& dev) {
    V4l2Options o;
    o.device = dev;
    try {
      V4l2Source cam(o, drv);
    } catch (const SourceError& e) {
      EXPECT_EQ(drv.openFds, 0) << "nothing left open after a failure";
      EXPECT_EQ(drv.mapped, 0);
      return std::string(e.what());
    }
    return std::string("no error");
  };
  FakeV4l2 a;
  EXPECT_NE(message(a, "/dev/video7").find("v4l2:/dev/video7: no such device; is the camera plugged in?"),
            std::string::npos);
  FakeV4l2 b;
  b.caps = V4L2_CAP_VIDEO_OUTPUT | V4L2_CAP_STREAMING;
  EXPECT_NE(message(b, "/dev/video0").find("not a video capture node"), std::string::npos);
  FakeV4l2 c;
  c.formats = {V4L2_PIX_FMT_RGB24, V4L2_PIX_FMT_H264};
  EXPECT_NE(message(c, "/dev/video0").find("offers none of GREY, YUYV, NV12, MJPG (it offers RGB3, H264)"),
            std::string::npos);
  FakeV4l2 d;
  d.caps = V4L2_CAP_VIDEO_CAPTURE;
  EXPECT_NE(message(d, "/dev/video0").find("streaming"), std::string::npos);
}

TEST(V4l2, SelectsTheConfiguredInput) {
  FakeV4l2 drv;
  drv.inputs = 4;
  V4l2Options o;
  o.input = 3;
  V4l2Source cam(o, drv);
  EXPECT_EQ(drv.input, 3);
  FakeV4l2 one;
  o.input = 2;
  try {
    V4l2Source bad(o, one);
    ADD_FAILURE() << "opened a camera without input 2";
  } catch (const SourceError& e) {
    EXPECT_NE(std::string(e.what()).find("has no input 2"), std::string::npos) << e.what();
  }
}

TEST(V4l2, SilentCameraIsLostAndComesBack) {
  FakeV4l2 drv;
  drv.faults[10] = Fault::Silent;
  V4l2Options o;
  o.silentPolls = 1;
  V4l2Source cam(o, drv);
  GreyFrame f = frameFor(cam);
  int lost = 0, frames = 0;
  for (int i = 0; i < 40; ++i) (cam.read(f) == ReadStatus::Lost ? lost : frames)++;
  EXPECT_EQ(lost, 1) << "one silent poll with silentPolls = 1: lost, reopened at once";
  EXPECT_EQ(cam.counters().losses.load(), 1u);
  EXPECT_EQ(cam.counters().reopens.load(), 1u);
  EXPECT_EQ(frames, 39);
}

// A camera unplugged 100 times in a row, each time with one failed reopen before it is
// back: every loss closes the device and unmaps every buffer, every return maps the same
// number again, and the counters say 100 of each. A reopen allocates the same each time
// (the formats' list, the card's name): no growth from one unplug to the next.
TEST(V4l2, HundredUnplugsInARowLeakNothing) {
  FakeV4l2 drv;
  for (uint64_t k = 1; k <= 100; ++k) drv.faults[5 * k] = Fault::Unplug;
  drv.failedOpensAfterUnplug = 1;
  V4l2Options o;
  V4l2Source cam(o, drv);
  GreyFrame f = frameFor(cam);
  int frames = 0, badWhileLost = 0, badWhileUp = 0;
  size_t allocAt[101] = {};
  uint64_t seenLosses = 0;
  for (int i = 0; i < 2000 && cam.counters().reopens.load() < 100; ++i) {
    const ReadStatus r = cam.read(f);
    if (r == ReadStatus::Lost) {
      if (drv.openFds != 0 || drv.mapped != 0) ++badWhileLost;
      const uint64_t l = cam.counters().losses.load();
      if (l != seenLosses) allocAt[l] = test::allocationCount(), seenLosses = l;
      continue;
    }
    ASSERT_EQ(r, ReadStatus::Frame);
    if (drv.openFds != 1 || drv.mapped != o.buffers) ++badWhileUp;
    ++frames;
  }
  EXPECT_EQ(cam.counters().losses.load(), 100u);
  EXPECT_EQ(cam.counters().reopens.load(), 100u);
  EXPECT_EQ(badWhileLost, 0) << "device closed and buffers unmapped while lost";
  EXPECT_EQ(badWhileUp, 0) << "one descriptor and the same buffers while streaming";
  EXPECT_GE(frames, 400);
  EXPECT_EQ(allocAt[90] - allocAt[80], allocAt[20] - allocAt[10]) << "the same per reopen";
  EXPECT_EQ(drv.backoffTotalMs, 100 * (250 + 500)) << "the back-off restarts at each loss";
}

// A driver that only hands over buffers it flagged as errors, or frames too short for
// the format, used to keep read() (and the capture thread, and a shutdown) waiting for
// ever: a bound of wake-ups without a usable frame makes it a lost camera, reopened.
TEST(V4l2, OnlyUnusableFramesIsALostCameraNotAHang) {
  FakeV4l2 drv;
  for (uint64_t n = 20; n < 120; ++n) drv.faults[n] = Fault::ErrorFlag;
  for (uint64_t n = 150; n < 250; ++n) drv.bytesusedOf[n] = 1000;  // a 320x240 YUYV frame is 153,600
  V4l2Options o;
  o.unusableWakes = 10;
  V4l2Source cam(o, drv);
  GreyFrame f = frameFor(cam);
  int frames = 0, lost = 0;
  std::string reasons;
  for (int i = 0; i < 200 && drv.produced < 300; ++i) {
    if (cam.read(f) == ReadStatus::Lost) {
      ++lost;
      reasons += std::string(cam.lostReason()) + ";";
    } else {
      ++frames;
    }
  }
  EXPECT_EQ(lost, 20) << reasons;  // 100 bad frames, 10 each loss, twice over
  EXPECT_NE(reasons.find("only unusable frames (flagged as errors)"), std::string::npos) << reasons;
  EXPECT_NE(reasons.find("only unusable frames (corrupt or short)"), std::string::npos) << reasons;
  EXPECT_GT(frames, 60) << "frames again after each stretch";
}

// Capture times: the driver's CLOCK_MONOTONIC stamp when it is one (before the dequeue,
// less than a second old, not before the last frame's); else the dequeue's time. A
// driver's stamps from another clock, from the future or far in the past never reach the
// pipeline, whose smoothing runs on them.
TEST(V4l2, DriverTimestampsAreTakenOnlyWhenSane) {
  FakeV4l2 drv;
  const int64_t t0 = monotonicNs();
  const auto tv = [](int64_t ns) {
    return timeval{static_cast<time_t>(ns / 1000000000), static_cast<suseconds_t>(ns / 1000 % 1000000)};
  };
  drv.timestampOf[3] = tv(t0 + 3600 * 1000000000LL);              // an hour in the future
  drv.timestampOf[4] = tv(t0 - 3600 * 1000000000LL);              // an hour old
  drv.timestampOf[5] = timeval{1700000000, 0};                    // the wall clock's seconds
  drv.timestampOf[6] = timeval{static_cast<time_t>(1) << 40, 0};  // no clock at all
  drv.timestampOf[7] = timeval{1, -5};                            // malformed
  V4l2Options o;
  V4l2Source cam(o, drv);
  GreyFrame f = frameFor(cam);
  int64_t last = 0;
  for (int n = 0; n < 10; ++n) {
    const int64_t before = monotonicNs();
    ASSERT_EQ(cam.read(f), ReadStatus::Frame);
    const int64_t after = monotonicNs();
    EXPECT_GE(f.captureNs, last) << "frame " << n;
    EXPECT_LE(f.captureNs, after) << "frame " << n;
    EXPECT_GT(f.captureNs, before - 1000000000) << "frame " << n;
    if (n >= 3 && n <= 7) {
      EXPECT_GE(f.captureNs, before) << "frame " << n << ": the dequeue's time";
    }
    EXPECT_EQ(f.timeNs, f.captureNs);
    last = f.captureNs;
  }
}

// The rate the driver settles on is the rate the pipeline is told: a 5 fps and a 60 fps
// camera as such; an interval no camera has (1/0, 1000/1) is the rate asked for.
TEST(V4l2, FrameRateIsTheDriversWhenItIsARate) {
  const auto rateWith = [](v4l2_fract reported) {
    FakeV4l2 drv;
    drv.reportedInterval = reported;
    V4l2Source cam(V4l2Options{}, drv);
    return cam.fps();
  };
  EXPECT_NEAR(rateWith({1, 5}), 5.0, 1e-9);
  EXPECT_NEAR(rateWith({1, 60}), 60.0, 1e-9);
  EXPECT_NEAR(rateWith({1001, 30000}), 29.97, 1e-3);
  EXPECT_NEAR(rateWith({1, 0}), 24.0, 1e-9);
  EXPECT_NEAR(rateWith({1000, 1}), 24.0, 1e-9);
}

}  // namespace
}  // namespace eriface

namespace eriface {
namespace {

// This machine has no camera libcamera can drive: the error says so and what to try.
TEST(Libcamera, NoCameraIsAClearError) {
  try {
    auto s = openLibcameraSource(LibcameraOptions{});
    GTEST_SKIP() << "a camera is present: " << s->describe();
  } catch (const SourceError& e) {
    EXPECT_NE(std::string(e.what()).find("libcamera: no camera found"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("v4l2:/dev/video0"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace eriface
