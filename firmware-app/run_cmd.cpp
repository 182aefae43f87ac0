// `eriface run`: the device pipeline.
//
//   capture ──frame mailbox──► vision ──FAP mailbox──► render
//                                 ▲
//   signals / `eriface calibrate` ─┘ (SPSC command queue)     supervisor (main thread):
//                                                              stats, journal, watchdog
//
// Each arrow is a lock-free triple buffer: the writer never waits and the reader takes
// the newest value, so a slow stage drops frames (counted) instead of queueing latency.
// Every buffer is allocated before the threads start; the program counts its own heap
// allocations after warm-up.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <bitset>
#include <cerrno>
#include <cstring>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <string>
#include <mutex>
#include <thread>

#include "accuracy.hpp"
#include "camera/libcamera_source.hpp"
#include "camera/v4l2_source.hpp"
#include "display/kms_display.hpp"
#include "gpio/gpio_button.hpp"
#include "render/debug_overlay.hpp"
#include "alloc_count.hpp"
#include "calibration_store.hpp"
#include "cli_error.hpp"
#include "commands.hpp"
#include "config.hpp"
#include "detect/cascade_file.hpp"
#include "detect/face_aligner.hpp"
#include "eri/frame_input.hpp"
#include "eri/model.hpp"
#include "fap/fap_file.hpp"
#include "pipeline/calibration.hpp"
#include "pipeline/mailbox.hpp"
#include "pipeline/one_euro.hpp"
#include "pipeline/spsc_queue.hpp"
#include "pipeline/stats.hpp"
#include "render/avatar_view.hpp"
#include "service/service.hpp"
#include "synth/synth_source.hpp"

namespace eriface {
namespace {

enum class Command : uint8_t { Calibrate };

// What vision hands to render for one camera frame.
struct FapMessage {
  FapFrame faps;
  uint64_t sequence = 0;
  int64_t captureNs = 0;
  int truthIndex = -1;
  FaceState face = FaceState::Searching;
  FaceProblem problem = FaceProblem::NoFace;
  bool estimated = false;  // the FAPs are this frame's estimate (else idle or held)
  CalibrationState calibration = CalibrationState::Uncalibrated;
  CalibrationReject reject = CalibrationReject::None;
  // For the debug overlay (filled only while it is on; the buffers are sized at start-up).
  bool overlay = false, faceFound = false, hasEri = false;
  Box box;
  EyePair eyes;
  std::vector<uint8_t> camera;
  std::vector<int16_t> eri;
};

// Thrown when devices the config asks for are missing: one line per device.
class DeviceError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Stats {
  Counter captured, captureDrops, visionFrames, visionDrops, rendered, estimated;
  Counter faceTracking, faceLost, faceSearching;
  LatencyHistogram latency, visionCost, renderCost;
};

void ensureParent(const std::string& path) {
  auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent);
}

// capture_ns,fap3,fap4,...: one row per displayed frame, a column for each FAP any frame set.
void writeFapCsv(const std::string& path, const FapSequence& seq, const std::vector<int64_t>& times) {
  std::bitset<kNumFaps + 1> used;
  for (const FapFrame& f : seq.frames) used |= f.mask;
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot open for writing");
  out << "capture_ns";
  for (int n = 1; n <= kNumFaps; ++n)
    if (used.test(static_cast<size_t>(n))) out << ",fap" << n;
  out << '\n';
  for (size_t i = 0; i < seq.frames.size(); ++i) {
    out << times[i];
    for (int n = 1; n <= kNumFaps; ++n)
      if (used.test(static_cast<size_t>(n))) out << ',' << seq.frames[i].get(n);
    out << '\n';
  }
  if (!out.flush()) throw std::runtime_error(path + ": write failed");
}

uint32_t parseSeed(const std::string& s) {
  const std::string args = s.substr(6);
  if (args.rfind("seed=", 0) != 0) throw UsageError("--source " + s + ": expected synth:seed=N");
  try {
    size_t used = 0;
    const unsigned long v = std::stoul(args.substr(5), &used);
    if (used != args.size() - 5 || v > 0xFFFFFFFFul) throw std::invalid_argument("");
    return static_cast<uint32_t>(v);
  } catch (const std::exception&) {
    throw UsageError("--source " + s + ": the seed must be a non-negative integer");
  }
}

// The avatar when nobody is calibrated (or nobody is there): neutral, with a blink every
// few seconds and a slow, small head sway, so the kiosk looks alive.
void idleFaps(double t, FapFrame& f) {
  f = FapFrame{};
  const double period = 3.7, phase = std::fmod(t, period);
  if (phase < 0.22) {
    const float k = static_cast<float>(std::sin(phase / 0.22 * 3.14159265));
    f.set(19, 1000 * k);
    f.set(20, 1000 * k);
  }
  f.set(48, static_cast<float>(2500 * std::sin(t * 0.41)));  // AU (1e-5 rad): ~1.4 degrees
  f.set(49, static_cast<float>(4000 * std::sin(t * 0.23 + 1.0)));
  f.set(50, static_cast<float>(1500 * std::sin(t * 0.31 + 2.0)));
}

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

std::atomic<int> gSignal{0};
extern "C" void onSignal(int s) { gSignal.store(s, std::memory_order_relaxed); }

}  // namespace

int runRun(const RunOptions& opt) {
  // ---- configuration: defaults < config file < command line -------------------------
  Config cfg;
  if (!opt.config.empty())
    cfg = loadConfig(opt.config);
  else if (std::filesystem::exists(kDefaultConfigPath))
    cfg = loadConfig(kDefaultConfigPath);
  if (!opt.source.empty()) cfg.source = opt.source;
  if (!opt.display.empty()) cfg.display = opt.display;
  if (!opt.model.empty()) cfg.model = opt.model;
  if (cfg.model.empty()) cfg.model = defaultModelPath();
  if (!opt.stateDir.empty()) cfg.stateDir = opt.stateDir;
  if (opt.calibrateFromStart) cfg.calibrateFromStart = true;
  if (opt.freeRun) cfg.freeRun = true;
  if (opt.overlay) cfg.overlay = true;
  const bool isKms = cfg.display == "kms" || cfg.display.rfind("kms:", 0) == 0;
  if (cfg.display.rfind("kms:", 0) == 0) cfg.kmsDevice = cfg.display.substr(4);
  if (!isKms && cfg.display != "headless" && cfg.display != "none")
    throw UsageError("--display " + cfg.display + ": expected kms, kms:/dev/dri/cardN, headless or none");
  if (!opt.record.empty() && cfg.display != "headless")
    throw UsageError("--record needs --display headless (the screen's picture is not read back)");
  const bool isSynth = cfg.source == "synth" || cfg.source.rfind("synth:", 0) == 0;
  const bool isFile = cfg.source.rfind("file:", 0) == 0;
  const bool isV4l2 = cfg.source.rfind("v4l2:", 0) == 0;
  const bool isLibcamera = cfg.source == "libcamera" || cfg.source.rfind("libcamera:", 0) == 0;
  if (!isSynth && !isFile && !isV4l2 && !isLibcamera)
    throw UsageError("--source " + cfg.source + ": expected v4l2:/dev/videoN, libcamera[:ID], file:PATH or synth:seed=N");
  if (isV4l2 && cfg.source.size() == 5) throw UsageError("--source v4l2: needs the device, e.g. v4l2:/dev/video0");
  Service service;

  // ---- start-up: everything allocated here ------------------------------------------
  std::unique_ptr<FrameSource> source;
  SynthSource* synth = nullptr;
  // The devices the config asks for: each missing one is named, all of them at once.
  std::vector<std::string> missing;
  if (isV4l2) {
    V4l2Options vo;
    vo.device = cfg.source.substr(5);
    vo.width = cfg.captureWidth;
    vo.height = cfg.captureHeight;
    vo.fps = cfg.captureFps;
    vo.input = cfg.captureInput;
    try {
      source = std::make_unique<V4l2Source>(vo);
    } catch (const SourceError& e) {
      missing.push_back(std::string("camera: ") + e.what());
    }
  } else if (isLibcamera) {
    LibcameraOptions lo;
    if (cfg.source.size() > 10) lo.id = cfg.source.substr(10);
    lo.width = cfg.captureWidth;
    lo.height = cfg.captureHeight;
    lo.fps = cfg.captureFps;
    try {
      source = openLibcameraSource(lo);
    } catch (const SourceError& e) {
      missing.push_back(std::string("camera: ") + e.what());
    }
  }
  std::unique_ptr<KmsDisplay> screen;
  if (isKms) {
    try {
      screen = std::make_unique<KmsDisplay>(KmsOptions{cfg.kmsDevice, cfg.kmsConnector, cfg.kmsMode});
    } catch (const RenderError& e) {
      missing.push_back(e.what());
    }
  }
  std::unique_ptr<GpioButton> button;
  if (cfg.gpioEnabled) {
    GpioOptions go;
    go.chip = cfg.gpioChip;
    go.line = cfg.gpioLine;
    go.activeLow = cfg.gpioActiveLow;
    go.bias = cfg.gpioBias;
    go.debounce.settleNs = static_cast<int64_t>(cfg.debounceMs) * 1000000;
    go.debounce.longPressNs = static_cast<int64_t>(cfg.longPress * 1e9);
    try {
      button = std::make_unique<GpioButton>(go);
    } catch (const GpioError& e) {
      missing.push_back(e.what());
    }
  }
  if (!missing.empty()) {
    std::string all;
    for (const std::string& m : missing) all += (all.empty() ? "" : "\neriface: ") + m;  // main prints it
    throw DeviceError(all);
  }
  if (isFile) {
    SourceOptions so;
    so.freeRun = cfg.freeRun;
    try {
      source = openFileSource(cfg.source.substr(5), so);
    } catch (const SourceError& e) {
      throw UsageError(e.what());
    }
  }
  EriModel model;
  try {
    model = readModelFile(cfg.model);
  } catch (const std::exception& e) {
    throw UsageError(std::string(e.what()) + " (set [model] path or --model)");
  }
  EriEngine engine(model);
  const CanonicalGeometry& g = model.geometry;
  const std::vector<int> faps = model.faps();
  if (isSynth) {
    const uint32_t seed = cfg.source == "synth" ? 1u : parseSeed(cfg.source);
    const int n = opt.frames > 0 ? std::min(opt.frames, 2400) : 1200;
    std::fprintf(stderr, "eriface: rendering the synthetic camera's %d frames (seed %u) before starting\n", n, seed);
    auto s = std::make_unique<SynthSource>(seed, n);
    synth = s.get();
    source = std::move(s);
  }
  if (cfg.cameraLostAfterFrames > 0)
    source = std::make_unique<UnpluggingSource>(std::move(source), cfg.cameraLostAfterFrames, cfg.cameraLostForS);
  LbpCascade cascade;
  try {
    cascade = loadLbpCascade(kDefaultFaceCascade);
  } catch (const CascadeError& e) {
    throw std::runtime_error(std::string(e.what()) + " (install Debian's opencv-data)");
  }
  FaceAligner aligner(cascade, g, source->width(), source->height());
  CalibrationParams cp;
  cp.frames = cfg.calibrationFrames;
  cp.timeoutFrames = static_cast<int>(cfg.calibrationTimeout * source->fps());
  FrameInput input(model);  // the vision thread's alone once it starts
  Calibrator calibrator(g, model.mask, cp, input.patchPixels());
  const std::string calibrationPath = (std::filesystem::path(cfg.stateDir) / kCalibrationFileName).string();
  std::string calibrationNote = "calibrating from the start of the source";
  if (!cfg.calibrateFromStart) {
    try {
      calibrator.adopt(loadCalibration(calibrationPath, g));
      aligner.setReference(calibrator.record());
      input.setNeutral(calibrator.record());
      calibrationNote = "calibration loaded from " + calibrationPath;
    } catch (const CalibrationFileError& e) {
      calibrationNote = std::string(e.what()) + "; waiting for a calibration";
    } catch (const CalibrationError& e) {
      calibrationNote = calibrationPath + ": " + e.what() + "; waiting for a calibration";
    }
  }
  std::unique_ptr<AvatarView> avatar;
  if (cfg.display != "none") {
    AvatarParams look;
    look.headRows = cfg.headRows;
    look.headCols = cfg.headCols;
    if (screen) {
      screen->bind();
      avatar = std::make_unique<AvatarView>(look, std::move(screen));
    } else {
      avatar = std::make_unique<AvatarView>(look, cfg.width, cfg.height, 2);
    }
    avatar->release();  // the render thread binds it
  }
  const int screenW = avatar ? avatar->width() : cfg.width, screenH = avatar ? avatar->height() : cfg.height;
  // The layer over the avatar: the visitor's prompt, or the debug overlay.
  DebugOverlay layer(screenW, screenH, g, model.mask);
  std::atomic<bool> overlayOn{cfg.overlay};
  cv::VideoWriter writer;
  cv::Mat recordBgr;
  if (!opt.record.empty()) {
    ensureParent(opt.record);
    writer.open(opt.record, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), source->fps(), cv::Size(screenW, screenH));
    if (!writer.isOpened()) throw std::runtime_error(opt.record + ": cannot open for writing an MJPG video");
    recordBgr.create(screenH, screenW, CV_8UC3);
  }
  const int maxFrames = opt.frames;
  FapSequence fapOut;
  fapOut.name = "eriface_run";
  fapOut.fps = source->fps();
  // Room for an hour at 24 fps when the run has no end (frames beyond it are not written).
  // A .csv keeps each frame's capture time (CLOCK_MONOTONIC) beside its FAPs, so a test can
  // line the estimates up with what the camera was shown; a .fap is the MPEG-4 text format.
  std::vector<int64_t> fapTimes;
  const bool fapCsv = opt.fapOut.size() > 4 && opt.fapOut.compare(opt.fapOut.size() - 4, 4, ".csv") == 0;
  if (!opt.fapOut.empty()) {
    fapOut.frames.reserve(static_cast<size_t>(maxFrames > 0 ? maxFrames : 86400));
    if (fapCsv) fapTimes.reserve(fapOut.frames.capacity());
  }
  std::vector<FapAccuracy> accuracy(faps.size());

  Mailbox<GreyFrame> frameBox;
  frameBox.forEachSlot([&](GreyFrame& f) {
    f.pixels.assign(static_cast<size_t>(source->width()) * static_cast<size_t>(source->height()), 0);
  });
  Mailbox<FapMessage> fapBox;
  fapBox.forEachSlot([&](FapMessage& m) {
    m.camera.assign(static_cast<size_t>(source->width()) * static_cast<size_t>(source->height()), 0);
    m.eri.assign(model.mask.size(), 0);
  });
  SpscQueue<Command, 16> commands;
  Stats st;
  std::atomic<bool> stop{false}, captureDone{false};
  std::atomic<uint64_t> visionSeen{0};                  // frames vision finished (watchdog)
  std::atomic<bool> calibrationReady{false};           // vision -> supervisor: persist record()
  std::atomic<int> calibState{static_cast<int>(calibrator.state())};
  std::atomic<int> faceState{0};
  std::atomic<bool> cameraLost{false};      // capture -> render, supervisor: the "no camera" state
  std::atomic<bool> stallNow{false};        // supervisor -> vision: test-only [testing] stall_file
  std::atomic<uint64_t> captureAttempts{0};  // capture is alive (reads returned, frames or not)
  std::atomic<uint64_t> cameraLosses{0}, cameraReturns{0};
  // Allocations of the frame threads (capture, vision, render) after warm-up: each thread
  // notes its own count when warm-up ends and adds what it allocated since at exit.
  std::atomic<bool> warm{false};
  std::atomic<uint64_t> frameThreadAllocations{0};
  std::atomic<uint64_t> warmTotal{0};
  auto allocationWatch = [&] {
    struct Watch {
      std::atomic<bool>& warm;
      std::atomic<uint64_t>& sum;
      bool noted = false;
      uint64_t base = 0;
      void poll() {
        if (!noted && warm.load(std::memory_order_acquire)) noted = true, base = threadHeapAllocations();
      }
      ~Watch() {
        if (noted) sum.fetch_add(threadHeapAllocations() - base, std::memory_order_relaxed);
      }
    };
    return Watch{warm, frameThreadAllocations};
  };
  if (cfg.calibrateFromStart) commands.tryPush(Command::Calibrate);

  // ---- capture ---------------------------------------------------------------------
  // --free-run on a file is offline processing: nothing may be dropped, so each stage waits
  // for the next one to take its value (a live source never waits).
  const bool lossless = isFile && cfg.freeRun;
  std::atomic<uint64_t> renderSeen{0};
  std::thread capture([&] {
    auto watch = allocationWatch();
    uint64_t n = 0;
    while (!stop.load(std::memory_order_relaxed)) {
      watch.poll();
      while (lossless && visionSeen.load(std::memory_order_acquire) < n && !stop.load(std::memory_order_relaxed))
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      GreyFrame& slot = frameBox.writeSlot();
      ReadStatus r;
      try {
        r = source->read(slot);
      } catch (const std::exception& e) {
        service.log(3, std::string("camera: ") + e.what());
        break;
      }
      captureAttempts.fetch_add(1, std::memory_order_relaxed);
      if (r == ReadStatus::Lost) {
        // The source reconnects by itself (with back-off); meanwhile the screen says so.
        if (!cameraLost.exchange(true, std::memory_order_acq_rel)) {
          cameraLosses.fetch_add(1, std::memory_order_relaxed);
          service.log(3, std::string("camera lost: ") + source->lostReason() + "; reconnecting");
        }
        continue;
      }
      if (r != ReadStatus::Frame) break;
      if (cameraLost.exchange(false, std::memory_order_acq_rel)) {
        cameraReturns.fetch_add(1, std::memory_order_relaxed);
        service.log(5, "camera back: " + source->describe());
      }
      if (frameBox.publish()) st.captureDrops.add();
      st.captured.add();
      ++n;
      if (maxFrames > 0 && n >= static_cast<uint64_t>(maxFrames)) break;
    }
    captureDone.store(true, std::memory_order_release);
  });

  // ---- vision ----------------------------------------------------------------------
  std::mutex failureMutex;  // only on the way out: a stage that failed
  std::string failure;
  auto fail = [&](const char* stage, const std::exception& e) {
    std::lock_guard<std::mutex> lock(failureMutex);
    if (failure.empty()) failure = std::string(stage) + ": " + e.what();
    stop.store(true);
  };
  std::thread vision([&] {
   try {
    auto watch = allocationWatch();
    std::vector<int16_t> eri(input.inputSize());
    std::vector<float> est(faps.size());
    std::vector<OneEuroFilter> filters;
    for (int f : faps) {
      OneEuroParams p;
      p.minCutoff = static_cast<float>(cfg.minCutoff);
      // Eyelids: a higher beta lets a blink through in a frame or two.
      p.beta = static_cast<float>(f >= 19 && f <= 22 ? cfg.eyelidBeta : cfg.beta);
      filters.emplace_back(p);
    }
    FapFrame held;
    int64_t lastNs = 0, lastFreshNs = 0;
    const double dt0 = 1.0 / source->fps();
    uint64_t frames = 0;
    while (!stop.load(std::memory_order_relaxed)) {
      watch.poll();
      if (auto c = commands.tryPop(); c && *c == Command::Calibrate && !calibrationReady.load(std::memory_order_acquire))
        calibrator.start();
      if (!frameBox.take()) {
        if (captureDone.load(std::memory_order_acquire) && !frameBox.take()) break;
        std::this_thread::sleep_for(std::chrono::microseconds(300));
        continue;
      }
      if ((cfg.stallVisionAfterFrames > 0 && frames >= static_cast<uint64_t>(cfg.stallVisionAfterFrames)) ||
          stallNow.load(std::memory_order_relaxed)) {
        // Test-only fault injection ([testing] stall_vision_after_frames, stall_file): a hung stage.
        while (!stop.load(std::memory_order_relaxed)) std::this_thread::sleep_for(std::chrono::milliseconds(50));
        break;
      }
      const int64_t t0 = monotonicNs();
      const GreyFrame& f = frameBox.readSlot();
      const GreyView view{f.pixels.data(), f.width, f.height, f.width};
      const AlignResult a = aligner.align(view);
      if (a.ok) input.warp(view, a.transform);
      const FaceObservation& face = *a.face;
      (face.state == FaceState::Tracking ? st.faceTracking : face.state == FaceState::Lost ? st.faceLost : st.faceSearching).add();
      faceState.store(static_cast<int>(face.state), std::memory_order_relaxed);
      if (calibrator.state() == CalibrationState::Collecting) {
        const auto ev = calibrator.feed(face, a.eyes, input.canonical(), input.patch());
        if (ev == Calibrator::Event::Accepted) {
          aligner.setReference(calibrator.record());
          input.setNeutral(calibrator.record());
          for (auto& fl : filters) fl.reset();
          // release: the record's contents are complete before the supervisor reads them.
          calibrationReady.store(true, std::memory_order_release);
        } else if (ev == Calibrator::Event::Rejected) {
          service.log(4, std::string("calibration rejected: ") + calibrationRejectName(calibrator.lastReject()) +
                             " (" + calibrationPrompt(calibrator.state(), calibrator.lastReject()) + ")");
        }
      }
      calibState.store(static_cast<int>(calibrator.state()), std::memory_order_relaxed);
      FapMessage& m = fapBox.writeSlot();
      m.sequence = f.sequence;
      m.captureNs = f.captureNs;
      m.truthIndex = f.truthIndex;
      m.face = face.state;
      m.problem = face.problem;
      m.calibration = calibrator.state();
      m.reject = calibrator.lastReject();
      m.estimated = false;
      m.overlay = overlayOn.load(std::memory_order_relaxed);
      m.faceFound = a.ok;
      m.hasEri = false;
      if (m.overlay) {
        std::copy(f.pixels.begin(), f.pixels.end(), m.camera.begin());
        m.box = face.box;
        m.eyes = a.eyes;
      }
      const double dt = lastNs ? static_cast<double>(f.captureNs - lastNs) * 1e-9 : dt0;
      lastNs = f.captureNs;
      const bool calibrated = calibrator.state() == CalibrationState::Calibrated && aligner.hasReference();
      if (calibrated && a.ok) {
        input.computeWarped(eri);
        engine.estimate(eri, est);
        if (m.overlay) {
          std::copy_n(eri.begin(), m.eri.size(), m.eri.begin());  // the ERI part
          m.hasEri = true;
        }
        held = FapFrame{};
        for (size_t k = 0; k < faps.size(); ++k) held.set(faps[k], std::round(filters[k].filter(est[k], static_cast<float>(dt))));
        held.set(50, std::round(-a.roll * 1e5f));  // FAP 50 counter-clockwise positive; image y is down
        m.faps = held;
        m.estimated = true;
        lastFreshNs = f.captureNs;
        st.estimated.add();
        if (synth && f.truthIndex >= 0)
          for (size_t k = 0; k < faps.size(); ++k) accuracy[k].add(synth->truth(f.truthIndex).get(faps[k]), held.get(faps[k]));
      } else if (calibrated && f.captureNs - lastFreshNs < 500000000) {
        m.faps = held;  // a moment without a face: hold (not fresh: estimated stays false)
      } else {
        idleFaps(static_cast<double>(f.captureNs) * 1e-9, m.faps);
      }
      if (fapBox.publish()) st.visionDrops.add();
      st.visionFrames.add();
      while (lossless && renderSeen.load(std::memory_order_acquire) < frames + 1 && !stop.load(std::memory_order_relaxed))
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      st.visionCost.add(static_cast<double>(monotonicNs() - t0) * 1e-3);
      visionSeen.store(++frames, std::memory_order_relaxed);
    }
   } catch (const std::exception& e) {
    fail("vision", e);
   }
  });

  // ---- render ----------------------------------------------------------------------
  std::atomic<bool> visionDone{false};
  std::thread render([&] {
   try {
    auto watch = allocationWatch();
    // The layer over the avatar: the visitor's prompt (repainted only when it changes: a
    // state change, not a frame) or, while it is on, the debug overlay (every frame).
    enum Caption { kNone, kPress, kKeepStill, kCalibrated, kNoCamera, kRejected };
    int captionId = -1;
    bool layerIsOverlay = false;
    int64_t calibratedAt = 0, rejectedAt = 0;
    CalibrationState lastState = CalibrationState::Uncalibrated;
    CalibrationReject lastReject = CalibrationReject::None, shownReject = CalibrationReject::None;
    int64_t lastShownNs = 0, fpsWindowStart = 0;
    uint64_t fpsWindowFrames = 0;
    double fpsNow = 0;
    FapMessage idle;  // what the screen shows while the camera is away
    auto show = [&](const FapMessage& m, bool lost) {
      const int64_t t0 = monotonicNs();
      if (m.calibration == CalibrationState::Calibrated && lastState == CalibrationState::Collecting) calibratedAt = t0;
      if (m.reject != CalibrationReject::None && m.reject != lastReject) rejectedAt = t0;
      lastState = m.calibration;
      lastReject = m.reject;
      const bool overlay = overlayOn.load(std::memory_order_relaxed);
      bool layerChanged = false;  // repainted this frame: the texture needs the new picture
      if (overlay) {
        OverlayFrame of;
        of.camera = m.overlay && !lost ? m.camera.data() : nullptr;
        of.cameraW = source->width();
        of.cameraH = source->height();
        of.cameraLost = lost;
        of.face = m.overlay && m.faceFound;
        of.box = m.box;
        of.eyes = m.eyes;
        of.eri = m.overlay && m.hasEri ? m.eri.data() : nullptr;
        of.faps = &m.faps;
        of.fapList = faps;
        of.estimated = m.estimated;
        of.fps = fpsNow;
        of.latencyP50Ms = st.latency.quantile(0.5) * 1e-3;
        of.latencyP99Ms = st.latency.quantile(0.99) * 1e-3;
        of.faceState = faceStateName(m.face);
        of.calibration = calibrationStateName(m.calibration);
        layer.paint(of);
        layerIsOverlay = true;
        layerChanged = true;
      } else {
        int want = kNone;
        if (lost) want = kNoCamera;
        else if (m.calibration == CalibrationState::Collecting) want = kKeepStill;
        else if (m.reject != CalibrationReject::None && t0 - rejectedAt < 4000000000) want = kRejected;
        else if (m.calibration == CalibrationState::Uncalibrated) want = kPress;
        else if (calibratedAt && t0 - calibratedAt < 3000000000) want = kCalibrated;
        if (want != captionId || layerIsOverlay || (want == kRejected && m.reject != shownReject)) {
          captionId = want;
          shownReject = m.reject;
          layerIsOverlay = false;
          const char* text = want == kNone         ? ""
                             : want == kCalibrated ? "calibrated"
                             : want == kNoCamera   ? "camera unavailable"
                             : want == kKeepStill  ? calibrationPrompt(CalibrationState::Collecting, CalibrationReject::None)
                             : want == kPress      ? calibrationPrompt(CalibrationState::Uncalibrated, CalibrationReject::None)
                                                   : calibrationPrompt(m.calibration, m.reject);
          layer.paintCaption(text);
          layerChanged = true;
        }
      }
      const bool withLayer = layerIsOverlay || captionId != kNone;
      int64_t shown = 0;
      if (avatar) {
        shown = avatar->render(m.faps, {}, withLayer ? layer.rgba() : nullptr, layerChanged);
        if (writer.isOpened()) {
          cv::Mat rgba(screenH, screenW, CV_8UC4, const_cast<uint8_t*>(avatar->rgba().data()));
          cv::cvtColor(rgba, recordBgr, cv::COLOR_RGBA2BGR);
          writer.write(recordBgr);
        }
      }
      const int64_t now = monotonicNs();
      if (shown == 0) shown = now;  // headless: done now; a screen: when the flip happened
      lastShownNs = now;
      if (++fpsWindowFrames >= 24 || now - fpsWindowStart > 2000000000) {
        if (fpsWindowStart) fpsNow = static_cast<double>(fpsWindowFrames) * 1e9 / static_cast<double>(now - fpsWindowStart);
        fpsWindowStart = now;
        fpsWindowFrames = 0;
      }
      st.renderCost.add(static_cast<double>(now - t0) * 1e-3);
      return shown;
    };
    while (true) {
      watch.poll();
      if (!fapBox.take()) {
        if (visionDone.load(std::memory_order_acquire) && !fapBox.take()) break;
        // No camera: keep the screen alive (the idle avatar, 10 frames a second) and say so.
        if (cameraLost.load(std::memory_order_acquire) && monotonicNs() - lastShownNs > 100000000) {
          idleFaps(static_cast<double>(monotonicNs()) * 1e-9, idle.faps);
          idle.calibration = static_cast<CalibrationState>(calibState.load(std::memory_order_relaxed));
          show(idle, true);
          continue;
        }
        std::this_thread::sleep_for(std::chrono::microseconds(300));
        continue;
      }
      const FapMessage& m = fapBox.readSlot();
      const int64_t shown = show(m, false);
      st.latency.add(static_cast<double>(shown - m.captureNs) * 1e-3);
      st.rendered.add();
      renderSeen.store(st.rendered.get(), std::memory_order_release);
      if (!opt.fapOut.empty() && fapOut.frames.size() < fapOut.frames.capacity()) {
        fapOut.frames.push_back(m.faps);
        if (fapCsv) fapTimes.push_back(m.captureNs);
      }
      // Warm-up: the first second of frames (lazy initialisation in libraries, first calibration).
      if (!warm.load(std::memory_order_relaxed) && st.rendered.get() >= 48) {
        warmTotal.store(heapAllocations(), std::memory_order_relaxed);
        warm.store(true, std::memory_order_release);
      }
    }
    if (avatar) avatar->release();  // back to the main thread, which destroys it
   } catch (const std::exception& e) {
    fail("render", e);
   }
  });

  // ---- supervisor (this thread): signals, calibration persistence, stats, watchdog ---
  struct sigaction sa {};
  sa.sa_handler = onSignal;
  sigemptyset(&sa.sa_mask);
  for (int s : {SIGINT, SIGTERM, SIGUSR1}) sigaction(s, &sa, nullptr);
  std::string pidFile = opt.pidFile;
  if (pidFile.empty() && std::getenv("RUNTIME_DIRECTORY"))  // systemd's RuntimeDirectory=
    pidFile = (std::filesystem::path(std::getenv("RUNTIME_DIRECTORY")) / "eriface.pid").string();
  if (!pidFile.empty()) {
    ensureParent(pidFile);
    std::ofstream(pidFile) << getpid() << '\n';
  }
  service.log(6, "source " + source->describe() + ", display " + (avatar ? avatar->target().describe() : cfg.display) +
                     ", model " + cfg.model + " (" + std::to_string(faps.size()) + " FAPs)" +
                     (button ? ", button " + button->describe() : std::string()) + "; " + calibrationNote);
  service.ready(std::string(calibrationPrompt(calibrator.state(), CalibrationReject::None)));
  const auto start = std::chrono::steady_clock::now();
  auto lastJournal = start;
  uint64_t lastVision = 0, lastRendered = 0, lastAttempts = 0;
  bool wasLost = false;
  auto lastTick = start;
  const auto watchdogPeriod = std::chrono::microseconds(service.watchdogEnabled() ? service.watchdogUs() / 3 : 1000000);
  int lastCalib = -1;
  while (!stop.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    // Test-only ([testing] stall_file): the vision stage hangs once this file exists.
    if (!cfg.stallFile.empty() && !stallNow.load(std::memory_order_relaxed) && access(cfg.stallFile.c_str(), F_OK) == 0) {
      service.log(4, "test fault: " + cfg.stallFile + " exists, the vision stage stalls now ([testing] stall_file)");
      stallNow.store(true, std::memory_order_relaxed);
    }
    const int sig = gSignal.exchange(0, std::memory_order_relaxed);
    if (sig == SIGINT || sig == SIGTERM) {
      service.log(6, std::string("stopping on ") + (sig == SIGINT ? "SIGINT" : "SIGTERM"));
      break;
    }
    if (sig == SIGUSR1) {
      service.log(6, "calibration requested (SIGUSR1): look at the camera and keep still");
      if (!commands.tryPush(Command::Calibrate)) service.log(4, "calibration request dropped: the queue is full");
    }
    if (button)
      for (ButtonEvent ev; (ev = button->poll(monotonicNs())) != ButtonEvent::None;) {
        if (ev == ButtonEvent::Press) {
          service.log(6, "calibration requested (button): look at the camera and keep still");
          if (!commands.tryPush(Command::Calibrate)) service.log(4, "calibration request dropped: the queue is full");
        } else {
          const bool on = !overlayOn.load(std::memory_order_relaxed);
          overlayOn.store(on, std::memory_order_relaxed);
          service.log(6, std::string("debug overlay ") + (on ? "on" : "off") + " (button held)");
        }
      }
    if (calibrationReady.load(std::memory_order_acquire)) {
      try {
        saveCalibration(calibrationPath, calibrator.record());
        service.log(5, "calibration accepted (" + std::to_string(calibrator.record().frames) + " neutral frames), saved to " +
                           calibrationPath);
      } catch (const CalibrationFileError& e) {
        service.log(3, std::string("calibration accepted but not saved: ") + e.what());
      }
      calibrationReady.store(false, std::memory_order_release);
    }
    const int cs = calibState.load(std::memory_order_relaxed);
    const bool lostNow = cameraLost.load(std::memory_order_acquire);
    if (cs != lastCalib || lostNow != wasLost) {
      service.status(lostNow ? std::string("no camera: ") + source->lostReason() + "; reconnecting"
                             : std::string(calibrationPrompt(static_cast<CalibrationState>(cs), CalibrationReject::None)));
      lastCalib = cs;
      wasLost = lostNow;
    }
    const auto now = std::chrono::steady_clock::now();
    if (now - lastTick >= watchdogPeriod) {
      const uint64_t v = visionSeen.load(std::memory_order_relaxed);
      const uint64_t attempts = captureAttempts.load(std::memory_order_relaxed);
      // Only when frames advanced, or while the camera is away and capture keeps trying to
      // get it back (a missing camera is not a hung program: restarting would not help).
      if (v != lastVision || (lostNow && attempts != lastAttempts)) service.watchdog();
      lastAttempts = attempts;
      const double secs = std::chrono::duration<double>(now - lastTick).count();
      const double fps = static_cast<double>(st.rendered.get() - lastRendered) / secs;
      lastVision = v;
      lastRendered = st.rendered.get();
      lastTick = now;
      if (now - lastJournal >= std::chrono::duration<double>(cfg.journalInterval)) {
        lastJournal = now;
        JournalFields jf;
        jf.fps = fps;
        jf.face = lostNow ? "none" : faceStateName(static_cast<FaceState>(faceState.load(std::memory_order_relaxed)));
        jf.camera = lostNow ? "lost" : "ok";
        jf.calibrated = cs == static_cast<int>(CalibrationState::Calibrated);
        jf.latencyP50Ms = st.latency.quantile(0.5) * 1e-3;
        jf.latencyP99Ms = st.latency.quantile(0.99) * 1e-3;
        jf.drops = st.captureDrops.get() + st.visionDrops.get();
        char line[256];
        std::snprintf(line, sizeof line, "%.1f fps, camera %s, face %s, %s, latency p50 %.0f ms p99 %.0f ms, %llu drops", fps, jf.camera, jf.face,
                      calibrationStateName(static_cast<CalibrationState>(cs)), jf.latencyP50Ms, jf.latencyP99Ms,
                      static_cast<unsigned long long>(jf.drops));
        service.logStats(line, jf);
      }
    }
    if (captureDone.load(std::memory_order_acquire) && !cameraLost.load() && visionSeen.load(std::memory_order_relaxed) >= st.captured.get() -
                                                           st.captureDrops.get())
      break;
  }
  service.stopping();
  stop.store(true);
  capture.join();
  vision.join();
  visionDone.store(true, std::memory_order_release);
  render.join();
  if (calibrationReady.load(std::memory_order_acquire)) saveCalibration(calibrationPath, calibrator.record());
  if (!failure.empty()) {
    service.log(3, failure);
    throw std::runtime_error(failure);
  }
  const uint64_t allocAfterWarm = frameThreadAllocations.load();
  const uint64_t allocAfterWarmAll = warm.load() ? heapAllocations() - warmTotal.load() : 0;
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  // ---- results ---------------------------------------------------------------------
  double rSum = 0;
  int rCount = 0;
  for (size_t k = 0; k < accuracy.size(); ++k)  // expression FAPs; head pose is not an expression
    if (accuracy[k].rDefined() && (faps[k] < 48 || faps[k] > 50)) rSum += accuracy[k].r(), ++rCount;
  if (!opt.fapOut.empty()) {
    ensureParent(opt.fapOut);
    if (fapCsv)
      writeFapCsv(opt.fapOut, fapOut, fapTimes);
    else
      writeFapFile(opt.fapOut, fapOut);
  }
  const double fps = static_cast<double>(st.rendered.get()) / secs;
  if (!opt.statsJson.empty()) {
    ensureParent(opt.statsJson);
    nlohmann::json j = {
        {"source", cfg.source},
        {"display", cfg.display},
        {"model", cfg.model},
        {"seconds", secs},
        {"frames_captured", st.captured.get()},
        {"frames_processed", st.visionFrames.get()},
        {"frames_estimated", st.estimated.get()},
        {"frames_displayed", st.rendered.get()},
        {"fps", {{"capture", static_cast<double>(st.captured.get()) / secs},
                 {"vision", static_cast<double>(st.visionFrames.get()) / secs},
                 {"display", fps}}},
        {"dropped", {{"vision", st.captureDrops.get()}, {"render", st.visionDrops.get()}}},
        {"latency_ms", {{"p50", st.latency.quantile(0.5) * 1e-3}, {"p99", st.latency.quantile(0.99) * 1e-3}}},
        {"vision_ms", {{"p50", st.visionCost.quantile(0.5) * 1e-3}, {"p99", st.visionCost.quantile(0.99) * 1e-3}}},
        {"render_ms", {{"p50", st.renderCost.quantile(0.5) * 1e-3}, {"p99", st.renderCost.quantile(0.99) * 1e-3}}},
        {"face_frames", {{"tracking", st.faceTracking.get()}, {"lost", st.faceLost.get()}, {"searching", st.faceSearching.get()}}},
        {"calibration", calibrationStateName(calibrator.state())},
        {"camera", {{"lost", cameraLosses.load()}, {"back", cameraReturns.load()}}},
        {"allocations_after_warmup", allocAfterWarm},
        {"allocations_after_warmup_all_threads", allocAfterWarmAll},
        {"mean_r_vs_truth", rCount ? rSum / rCount : 0.0},
        {"faps_scored", rCount}};
    std::ofstream(opt.statsJson) << j.dump(1) << '\n';
  }
  std::printf("eriface run: %llu frames displayed in %.1f s: %.1f frames per second; dropped %llu (vision) %llu "
              "(render); %llu heap allocations after warm-up\n",
              static_cast<unsigned long long>(st.rendered.get()), secs, fps,
              static_cast<unsigned long long>(st.captureDrops.get()), static_cast<unsigned long long>(st.visionDrops.get()),
              static_cast<unsigned long long>(allocAfterWarm));
  if (rCount > 0)
    std::printf("eriface run: estimated FAPs against the synthetic truth: mean Pearson r %.3f over %d FAPs\n",
                rSum / rCount, rCount);
  if (!opt.record.empty()) std::printf("eriface run: avatar video %s\n", opt.record.c_str());
  if (!opt.fapOut.empty()) std::printf("eriface run: FAPs %s\n", opt.fapOut.c_str());
  return 0;
}

}  // namespace eriface

namespace eriface {

int runCalibrate(const std::string& pidFile) {
  std::ifstream in(pidFile);
  long pid = 0;
  if (!(in >> pid) || pid <= 1)
    throw UsageError(pidFile + ": no running eriface found (start it with --pid-file, or the service writes " +
                     std::string(kDefaultPidFile) + ")");
  if (::kill(static_cast<pid_t>(pid), SIGUSR1) != 0)
    throw std::runtime_error("cannot signal process " + std::to_string(pid) + " from " + pidFile + ": " +
                             std::strerror(errno) + " (is it still running? are you allowed to signal it?)");
  std::printf("eriface calibrate: asked process %ld to calibrate: look at the camera with a neutral face\n", pid);
  return 0;
}

}  // namespace eriface
