#include "devices.hpp"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>
#include <vector>

#include "camera/libcamera_source.hpp"
#include "camera/v4l2_source.hpp"
#include "cli_error.hpp"

namespace eriface {
namespace {

// "synth:seed=N" or "synth:seed=N,imitate=GAIN/DELAY".
SynthSpec parseSynth(const std::string& s) {
  SynthSpec spec;
  if (s == "synth") return spec;
  std::string args = s.substr(6), imitate;
  if (const size_t comma = args.find(','); comma != std::string::npos) {
    imitate = args.substr(comma + 1);
    args = args.substr(0, comma);
  }
  if (args.rfind("seed=", 0) != 0) throw UsageError("--source " + s + ": expected synth:seed=N[,imitate=GAIN/DELAY]");
  try {
    size_t used = 0;
    const unsigned long v = std::stoul(args.substr(5), &used);
    if (used != args.size() - 5 || v > 0xFFFFFFFFul) throw std::invalid_argument("");
    spec.seed = static_cast<uint32_t>(v);
  } catch (const std::exception&) {
    throw UsageError("--source " + s + ": the seed must be a non-negative integer");
  }
  if (imitate.empty()) return spec;
  char* end = nullptr;
  const char* g = imitate.c_str() + 8;
  if (imitate.rfind("imitate=", 0) == 0) {
    spec.gain = std::strtod(g, &end);
    if (end != g && *end == '/') {
      const char* d = end + 1;
      spec.delayS = std::strtod(d, &end);
      if (end != d && *end == '\0' && spec.gain >= 0 && spec.gain < 3 && spec.delayS >= 0 && spec.delayS < 3) {
        spec.imitate = true;
        return spec;
      }
    }
  }
  throw UsageError("--source " + s +
                   ": imitate=GAIN/DELAY, a gain in 0-3 (0: a visitor who does not move) and a delay in 0-3 s (e.g. "
                   "imitate=0.8/0.4)");
}

// Test-only fault injection ([testing] capture_held_off_every_frames, capture_held_off_ms):
// the capture thread is held off (as by another process on the same cores) between taking
// a frame and handing it on, so the next frame is overdue and follows at once: a burst.
class HeldOffSource final : public FrameSource {
 public:
  HeldOffSource(std::unique_ptr<FrameSource> s, int everyFrames, int ms)
      : s_(std::move(s)), every_(everyFrames), ms_(ms) {}
  int width() const override { return s_->width(); }
  int height() const override { return s_->height(); }
  double fps() const override { return s_->fps(); }
  std::string describe() const override { return s_->describe(); }
  const char* lostReason() const override { return s_->lostReason(); }
  const FapFrame* truth(int index) const override { return s_->truth(index); }
  ReadStatus read(GreyFrame& out) override {
    const ReadStatus r = s_->read(out);
    if (r == ReadStatus::Frame && ++n_ % every_ == 0) std::this_thread::sleep_for(std::chrono::milliseconds(ms_));
    return r;
  }

 private:
  std::unique_ptr<FrameSource> s_;
  int every_, ms_, n_ = 0;
};

// Test-only fault injection ([testing] camera_lost_after_frames): the source reports Lost
// for a while, as an unplugged camera does while the backend tries to reopen it.
class UnpluggingSource final : public FrameSource {
 public:
  UnpluggingSource(std::unique_ptr<FrameSource> s, int afterFrames, double forSeconds)
      : s_(std::move(s)), after_(afterFrames), forNs_(static_cast<int64_t>(forSeconds * 1e9)) {}
  int width() const override { return s_->width(); }
  int height() const override { return s_->height(); }
  double fps() const override { return s_->fps(); }
  std::string describe() const override { return s_->describe(); }
  const char* lostReason() const override { return "device gone (test: [testing] camera_lost_after_frames)"; }
  const FapFrame* truth(int index) const override { return s_->truth(index); }
  ReadStatus read(GreyFrame& out) override {
    if (n_ == after_ && goneAt_ == 0) goneAt_ = monotonicNs();
    if (goneAt_ && monotonicNs() - goneAt_ < forNs_) {
      std::this_thread::sleep_for(std::chrono::milliseconds(250));  // a reopen attempt
      return ReadStatus::Lost;
    }
    ++n_;
    return s_->read(out);
  }

 private:
  std::unique_ptr<FrameSource> s_;
  int after_, n_ = 0;
  int64_t forNs_, goneAt_ = 0;
};

std::unique_ptr<FrameSource> openCamera(const Config& cfg, const DeviceKinds& k) {
  if (k.v4l2) {
    V4l2Options vo;
    vo.device = cfg.source.substr(5);
    vo.width = cfg.captureWidth;
    vo.height = cfg.captureHeight;
    vo.fps = cfg.captureFps;
    vo.input = cfg.captureInput;
    return std::make_unique<V4l2Source>(vo);
  }
  LibcameraOptions lo;
  if (cfg.source.size() > 10) lo.id = cfg.source.substr(10);
  lo.width = cfg.captureWidth;
  lo.height = cfg.captureHeight;
  lo.fps = cfg.captureFps;
  return openLibcameraSource(lo);
}

}  // namespace

std::unique_ptr<GpioButton> openButton(const Config& cfg, const std::string& chip) {
  GpioOptions go;
  go.chip = chip.empty() ? cfg.gpioChip : chip;
  go.line = cfg.gpioLine;
  go.activeLow = cfg.gpioActiveLow;
  go.bias = cfg.gpioBias;
  go.debounce.settleNs = static_cast<int64_t>(cfg.debounceMs) * 1000000;
  go.debounce.longPressNs = static_cast<int64_t>(cfg.longPress * 1e9);
  go.debounce.doublePressNs = static_cast<int64_t>(cfg.doublePressMs) * 1000000;
  return std::make_unique<GpioButton>(go);
}

DeviceKinds deviceKinds(Config& cfg) {
  DeviceKinds k;
  k.kms = cfg.display == "kms" || cfg.display.rfind("kms:", 0) == 0;
  if (cfg.display.rfind("kms:", 0) == 0) cfg.kmsDevice = cfg.display.substr(4);
  if (!k.kms && cfg.display != "headless" && cfg.display != "none")
    throw UsageError("--display " + cfg.display + ": expected kms, kms:/dev/dri/cardN, headless or none");
  k.synth = cfg.source == "synth" || cfg.source.rfind("synth:", 0) == 0;
  k.file = cfg.source.rfind("file:", 0) == 0;
  k.v4l2 = cfg.source.rfind("v4l2:", 0) == 0;
  k.libcamera = cfg.source == "libcamera" || cfg.source.rfind("libcamera:", 0) == 0;
  if (!k.synth && !k.file && !k.v4l2 && !k.libcamera)
    throw UsageError("--source " + cfg.source +
                     ": expected v4l2:/dev/videoN, libcamera[:ID], file:PATH or synth:seed=N");
  if (k.v4l2 && cfg.source.size() == 5) throw UsageError("--source v4l2: needs the device, e.g. v4l2:/dev/video0");
  return k;
}

Devices openDevices(const Config& cfg, const DeviceKinds& k) {
  Devices d;
  std::vector<std::string> missing;
  if (k.v4l2 || k.libcamera) {
    try {
      d.source = openCamera(cfg, k);
    } catch (const SourceError& e) {
      missing.push_back(std::string("camera: ") + e.what());
    }
  }
  if (k.kms) {
    try {
      d.screen = std::make_unique<KmsDisplay>(KmsOptions{cfg.kmsDevice, cfg.kmsConnector, cfg.kmsMode});
    } catch (const RenderError& e) {
      missing.push_back(e.what());
    }
  }
  if (cfg.gpioEnabled) {
    try {
      d.button = openButton(cfg);
    } catch (const GpioError& e) {
      missing.push_back(e.what());
    }
  }
  if (!missing.empty()) {
    std::string all;
    for (const std::string& m : missing) all += (all.empty() ? "" : "\neriface: ") + m;
    throw DeviceError(all);
  }
  if (k.file) {
    SourceOptions so;
    so.freeRun = cfg.freeRun;
    try {
      d.source = openFileSource(cfg.source.substr(5), so);
    } catch (const SourceError& e) {
      throw UsageError(e.what());
    }
  }
  return d;
}

void finishSource(Devices& d, const Config& cfg, const DeviceKinds& k, int frames, SynthOpener synth) {
  if (k.synth) {
    if (!synth)
      throw UsageError("--source " + cfg.source +
                       ": the synthetic camera is part of eriface-tools (eriface-tools run --source " + cfg.source +
                       "); the kiosk program takes v4l2:, libcamera or file: sources");
    SynthSpec spec = parseSynth(cfg.source);
    spec.frames = frames > 0 ? std::min(frames, 2400) : 1200;
    if (spec.imitate)
      std::fprintf(stderr,
                   "eriface: rendering the synthetic camera (seed %u: a visitor copying the enrollment at %.2f of its "
                   "size, %.2f s late, then performing) before starting\n",
                   spec.seed, spec.gain, spec.delayS);
    else
      std::fprintf(stderr, "eriface: rendering the synthetic camera's %d frames (seed %u) before starting\n",
                   spec.frames, spec.seed);
    d.source = synth(spec);
  }
  if (cfg.captureHeldOffEveryFrames > 0)
    d.source =
        std::make_unique<HeldOffSource>(std::move(d.source), cfg.captureHeldOffEveryFrames, cfg.captureHeldOffMs);
  if (cfg.cameraLostAfterFrames > 0)
    d.source = std::make_unique<UnpluggingSource>(std::move(d.source), cfg.cameraLostAfterFrames, cfg.cameraLostForS);
}

}  // namespace eriface
