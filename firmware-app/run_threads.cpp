// The loops of `eriface run`'s threads (run_pipeline.hpp says what they share).
#include <execinfo.h>
#include <fcntl.h>
#include <signal.h>
#include <ucontext.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "pipeline/prompt.hpp"
#include "run_enroll.hpp"
#include "run_pipeline.hpp"
#include "storage/storage.hpp"
#include "util/alloc_count.hpp"

namespace eriface {

namespace {

// A thread's allocation count after warm-up: noted when `warm` is first seen, added to
// `total` (the frame threads', the supervisor's or the fit's) when the thread ends.
class AllocationWatch {
 public:
  AllocationWatch(RunShared& s, std::atomic<uint64_t>& total) : s_(s), total_(total) {}
  explicit AllocationWatch(RunShared& s) : AllocationWatch(s, s.frameThreadAllocations) {}
  AllocationWatch(const AllocationWatch&) = delete;
  AllocationWatch& operator=(const AllocationWatch&) = delete;
  void poll() {
    if (!noted_ && s_.warm.load(std::memory_order_acquire)) noted_ = true, base_ = threadHeapAllocations();
  }
  ~AllocationWatch() {
    if (noted_) total_.fetch_add(threadHeapAllocations() - base_, std::memory_order_relaxed);
  }
  // Runs `f` (a rare event off the frame path: the screen made again) with its allocations,
  // and those since `since` (the failed frame's: its exception), counted in `other` instead.
  template <class F>
  auto offPath(std::atomic<uint64_t>& other, F&& f, uint64_t since = threadHeapAllocations()) {
    const uint64_t before = since;
    struct Moved {
      AllocationWatch& w;
      std::atomic<uint64_t>& other;
      uint64_t before;
      ~Moved() {
        const uint64_t n = threadHeapAllocations() - before;
        if (w.noted_) w.base_ += n, other.fetch_add(n, std::memory_order_relaxed);
      }
    } moved{*this, other, before};
    return f();
  }

 private:
  RunShared& s_;
  std::atomic<uint64_t>& total_;
  bool noted_ = false;
  uint64_t base_ = 0;
};

// The signals that arrived since the supervisor last looked, one bit each: a SIGTERM and a
// SIGUSR1 in the same 50 ms are both kept (one slot lost the first). A lock-free atomic
// fetch_or is async-signal-safe.
std::atomic<uint32_t> gSignals{0};
static_assert(std::atomic<uint32_t>::is_always_lock_free);
constexpr uint32_t bitOf(int s) { return s > 0 && s < 32 ? 1u << s : 0u; }
// Bit 0 (no signal has number 0): SIGUSR2 sent with kForgetSignalValue (eriface enroll --forget).
constexpr uint32_t kForgetBit = 1u;
extern "C" void onSignal(int s, siginfo_t* info, void*) {
  const bool forget =
      s == SIGUSR2 && info && info->si_code == SI_QUEUE && info->si_value.sival_int == kForgetSignalValue;
  gSignals.fetch_or(forget ? kForgetBit : bitOf(s), std::memory_order_relaxed);
}

}  // namespace

void RunShared::fail(const char* stage, const std::exception& e) {
  std::lock_guard<std::mutex> lock(failureMutex_);
  if (failure_.empty()) failure_ = std::string(stage) + ": " + e.what();
  stop.store(true);
}

std::string RunShared::failure() const {
  std::lock_guard<std::mutex> lock(failureMutex_);
  return failure_;
}

// ---- capture: blocks on the source and publishes each frame --------------------------
void captureLoop(RunContext& c) {
  RunShared& sh = c.shared;
  AllocationWatch watch(sh);
  uint64_t n = 0;
  // Thinning a fast camera: each frame earns keep (< 1) of a frame's credit, and a frame is
  // passed on when the credit reaches 1 (60 fps: 2 of every 5, 24 a second, evenly spaced).
  // A file read as fast as it goes (lossless) is never thinned.
  // A camera that comes back may run at another rate (vivid did: 24 fps, then 60 after a
  // replug): the share is taken again then.
  const auto share = [&] {
    const double fps = c.source().fps();
    return !c.lossless && fps > kThinAboveFps ? kVisionFps / fps : 1.0;
  };
  double keep = share(), credit = 1.0;
  while (!sh.stop.load(std::memory_order_relaxed)) {
    watch.poll();
    while (c.lossless && sh.visionSeen.load(std::memory_order_acquire) < n && !sh.stop.load(std::memory_order_relaxed))
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    GreyFrame& slot = c.frames.writeSlot();
    ReadStatus r;
    try {
      r = c.source().read(slot);
    } catch (const std::exception& e) {
      c.service.log(3, std::string("camera: ") + e.what());
      break;
    }
    sh.captureAttempts.fetch_add(1, std::memory_order_relaxed);
    if (r == ReadStatus::Lost) {
      // The source reconnects by itself (with back-off); meanwhile the screen says so.
      if (!sh.cameraLost.exchange(true, std::memory_order_acq_rel)) {
        sh.cameraLosses.fetch_add(1, std::memory_order_relaxed);
        c.service.log(3, std::string("camera lost: ") + c.source().lostReason() + "; reconnecting");
      }
      continue;
    }
    if (r != ReadStatus::Frame) break;
    if (sh.cameraLost.exchange(false, std::memory_order_acq_rel)) {
      sh.cameraReturns.fetch_add(1, std::memory_order_relaxed);
      c.service.log(5, "camera back: " + c.source().describe());
      keep = share();
    }
    ++n;
    const bool pass = credit >= 1.0;
    credit += pass ? keep - 1.0 : keep;
    if (!pass) {
      c.stats.skipped.add();
    } else {
      if (c.frames.publish()) c.stats.captureDrops.add();
      c.stats.captured.add();
    }
    if (c.maxFrames > 0 && n >= static_cast<uint64_t>(c.maxFrames)) break;
  }
  sh.captureDone.store(true, std::memory_order_release);
}

// ---- vision: never blocks; the vision stage turns each frame into FAPs ----------------
void visionLoop(RunContext& c) {
  RunShared& sh = c.shared;
  try {
    AllocationWatch watch(sh);
    uint64_t frames = 0;
    while (!sh.stop.load(std::memory_order_relaxed)) {
      watch.poll();
      if (auto cmd = c.commands.tryPop(); cmd && !sh.calibrationReady.load(std::memory_order_acquire)) {
        if (*cmd == Command::Calibrate) {
          // Another visitor: the generic model, and an enrollment under way is dropped.
          c.stage.cancelEnrollment();
          c.stage.personal().clear();
          c.stage.startCalibration();
        } else if (*cmd == Command::Enroll && !sh.fitBusy.load(std::memory_order_acquire)) {
          c.stage.startEnrollment();
        } else if (*cmd == Command::Forget) {
          c.stage.personal().clear();
        }
      }
      uint64_t skipped = 0;  // a backlog passed over (the vision stage slower than the camera)
      const bool got =
          c.frames.take(skipped) || (sh.captureDone.load(std::memory_order_acquire) ? c.frames.take(skipped) : false);
      if (skipped) c.stats.captureDrops.add(skipped);
      if (!got) {
        if (sh.captureDone.load(std::memory_order_acquire)) break;
        std::this_thread::sleep_for(std::chrono::microseconds(300));
        continue;
      }
      if ((c.cfg.stallVisionAfterFrames > 0 && frames >= static_cast<uint64_t>(c.cfg.stallVisionAfterFrames)) ||
          sh.stallNow.load(std::memory_order_relaxed)) {
        // Test-only fault injection ([testing] stall_vision_after_frames, stall_file): a hung stage.
        while (!sh.stop.load(std::memory_order_relaxed)) std::this_thread::sleep_for(std::chrono::milliseconds(50));
        break;
      }
      const int64_t t0 = monotonicNs();
      const GreyFrame& f = c.frames.readSlot();
      VisionFrame vf;
      vf.image = {f.pixels.data(), f.width, f.height, f.width};
      vf.sequence = f.sequence;
      vf.captureNs = f.captureNs;
      vf.timeNs = f.timeNs;
      vf.truthIndex = f.truthIndex;
      vf.truth = f.truthIndex >= 0 ? c.source().truth(f.truthIndex) : nullptr;
      FapMessage& m = c.messages.writeSlot();
      const auto ev = c.stage.process(vf, sh.overlayOn.load(std::memory_order_relaxed), m);
      if (ev == VisionStage::Event::CalibrationAccepted) {
        sh.calibrationReady.store(true, std::memory_order_release);  // the record is complete
      } else if (ev == VisionStage::Event::CalibrationRejected) {
        sh.calibrationRejected.store(static_cast<int>(c.stage.calibrator().lastReject()), std::memory_order_relaxed);
      } else if (ev == VisionStage::Event::EnrollmentEnded) {
        // The recorder is complete; a fit will read it, so no enrollment starts meanwhile.
        if (m.enrollEnd == EnrollmentEnd::Done) sh.fitBusy.store(true, std::memory_order_release);
        sh.enrollEnded.store(static_cast<int>(m.enrollEnd), std::memory_order_release);
      }
      (m.face == FaceState::Tracking ? c.stats.faceTracking
       : m.face == FaceState::Lost   ? c.stats.faceLost
                                     : c.stats.faceSearching)
          .add();
      sh.faceState.store(static_cast<int>(m.face), std::memory_order_relaxed);
      sh.calibState.store(static_cast<int>(m.calibration), std::memory_order_relaxed);
      if (m.estimated) c.stats.estimated.add();
      if (c.messages.publish()) c.stats.visionDrops.add();
      c.stats.visionFrames.add();
      while (c.lossless && sh.renderSeen.load(std::memory_order_acquire) < frames + 1 &&
             !sh.stop.load(std::memory_order_relaxed))
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      c.stats.visionCost.add(static_cast<double>(monotonicNs() - t0) * 1e-3);
      sh.visionSeen.store(++frames, std::memory_order_release);
    }
  } catch (const std::exception& e) {
    sh.fail("vision", e);
  }
}

// ---- render: draws the newest FAPs with the layer over them --------------------------
namespace {

class Renderer {
 public:
  explicit Renderer(RunContext& c) : c_(c) {
    if (c.writer.isOpened() && c.avatar) recordBgr_.create(c.avatar->height(), c.avatar->width(), CV_8UC3);
  }

  // Draws one message (`lost`: the camera is away) and returns when it was shown.
  int64_t show(const FapMessage& m, bool lost) {
    const int64_t t0 = monotonicNs();
    const bool promptChanged = prompt_.update(m.calibration, m.reject, lost, t0, &c_.stage.enrollmentPlan(),
                                              m.enrollStep, m.enrollLeftS, m.enrollEnd);
    bool layerChanged = false;  // repainted this frame: the texture needs the new picture
    if (c_.shared.overlayOn.load(std::memory_order_relaxed)) {
      paintOverlay(m, lost);
      prompt_.invalidate();
      layerIsOverlay_ = true;
      layerChanged = true;
    } else if (promptChanged || layerIsOverlay_) {
      c_.layer.paintCaption(prompt_.text());
      layerIsOverlay_ = false;
      layerChanged = true;
    }
    const bool withLayer = layerIsOverlay_ || prompt_.visible();
    int64_t shown = 0;
    if (c_.avatar) {
      shown = c_.avatar->render(m.faps, {}, withLayer ? c_.layer.rgba() : nullptr, layerChanged);
      if (c_.writer.isOpened()) record();
    }
    const int64_t now = monotonicNs();
    if (shown == 0) shown = now;  // headless: done now; a screen: when the flip happened
    lastShownNs_ = now;
    if (++fpsWindowFrames_ >= 24 || now - fpsWindowStart_ > 2000000000) {
      if (fpsWindowStart_)
        fpsNow_ = static_cast<double>(fpsWindowFrames_) * 1e9 / static_cast<double>(now - fpsWindowStart_);
      fpsWindowStart_ = now;
      fpsWindowFrames_ = 0;
    }
    c_.stats.renderCost.add(static_cast<double>(now - t0) * 1e-3);
    return shown;
  }
  int64_t lastShownNs() const { return lastShownNs_; }
  // A new screen (the display came back): its layer texture is empty, so the next frame
  // uploads the layer again.
  void screenChanged() {
    prompt_.invalidate();
    layerIsOverlay_ = true;
  }

 private:
  void paintOverlay(const FapMessage& m, bool lost) {
    OverlayFrame of;
    of.camera = m.overlay && !lost ? m.camera.data() : nullptr;
    of.cameraW = c_.source().width();
    of.cameraH = c_.source().height();
    of.cameraLost = lost;
    of.face = m.overlay && m.faceFound;
    of.box = m.box;
    of.eyes = m.eyes;
    of.eri = m.overlay && m.hasEri ? m.eri.data() : nullptr;
    of.faps = &m.faps;
    of.fapList = c_.stage.faps();
    of.estimated = m.estimated;
    of.fps = fpsNow_;
    of.latencyP50Ms = c_.stats.latency.quantile(0.5) * 1e-3;
    of.latencyP99Ms = c_.stats.latency.quantile(0.99) * 1e-3;
    of.faceState = faceStateName(m.face);
    of.calibration = calibrationStateName(m.calibration);
    c_.layer.paint(of);
  }
  void record() {
    cv::Mat rgba(c_.avatar->height(), c_.avatar->width(), CV_8UC4, const_cast<uint8_t*>(c_.avatar->rgba().data()));
    cv::cvtColor(rgba, recordBgr_, cv::COLOR_RGBA2BGR);
    c_.writer.write(recordBgr_);
  }

  RunContext& c_;
  VisitorPrompt prompt_;
  bool layerIsOverlay_ = false;
  int64_t lastShownNs_ = 0, fpsWindowStart_ = 0;
  uint64_t fpsWindowFrames_ = 0;
  double fpsNow_ = 0;
  cv::Mat recordBgr_;
};

// The display went away (its device unplugged, its driver unbound: a page flip or a swap
// fails): said once in the journal, the screen and the avatar's GL objects dropped, and
// made again every 2 s until a display opens. Meanwhile the frames vision sends are not
// shown (counted as render drops), and the watchdog is still fed (it follows the vision
// thread): systemd does not restart a service that waits for its screen, and the visitor
// sees the avatar again as soon as it is back. Without an opener (headless EGL) a render
// error ends the run, as before.
class ScreenKeeper {
 public:
  explicit ScreenKeeper(RunContext& c)
      : c_(c), w_(c.avatar ? c.avatar->width() : 0), h_(c.avatar ? c.avatar->height() : 0) {}
  bool lost() const { return lost_; }

  void lose(const RenderError& e) {
    if (!c_.reopenScreen) throw e;
    c_.shared.displayLosses.fetch_add(1, std::memory_order_relaxed);
    c_.shared.displayLost.store(true, std::memory_order_relaxed);  // STATUS= follows at the next tick
    c_.service.log(3, "display lost: " + withoutPrefix(e.what()) + "; trying to open it again every 2 s");
    c_.avatar.reset();  // its context is gone with the device; what it can free, it frees
    lost_ = true;
    nextTryNs_ = monotonicNs() + kRetryNs;
    lastError_.clear();
  }

  // While lost: an attempt every 2 s. True when the screen is back. A display that comes
  // back at another size (another monitor) ends the run, so that the service restarts at it.
  bool retry() {
    if (monotonicNs() < nextTryNs_) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      return false;
    }
    nextTryNs_ = monotonicNs() + kRetryNs;
    std::unique_ptr<AvatarScreen> screen;
    try {
      screen = c_.reopenScreen();
      // First frames (the neutral face, under the layer and without it) here, where their
      // allocations are the reconnection's: the GL driver builds each shader's code at its first draw in a new
      // context (llvmpipe's LLVM allocates thousands of times).
      screen->render(FapFrame{}, {}, c_.layer.rgba(), true);
      screen->render(FapFrame{}, {}, c_.layer.rgba(), false);
      screen->render(FapFrame{});
    } catch (const std::exception& e) {
      if (lastError_ != e.what()) c_.service.log(4, "display still away: " + withoutPrefix(e.what()));
      lastError_ = e.what();
      return false;
    }
    if (screen->width() != w_ || screen->height() != h_)
      throw RenderError("display: it came back at " + std::to_string(screen->width()) + "x" +
                        std::to_string(screen->height()) + ", not the " + std::to_string(w_) + "x" +
                        std::to_string(h_) + " of the start: the service ends so that it restarts at the new size");
    c_.avatar = std::move(screen);
    lost_ = false;
    c_.shared.displayReturns.fetch_add(1, std::memory_order_relaxed);
    c_.shared.displayLost.store(false, std::memory_order_relaxed);
    c_.service.log(5, "display back: " + c_.avatar->target().describe());
    return true;
  }

 private:
  static constexpr int64_t kRetryNs = 2'000'000'000;
  static std::string withoutPrefix(const std::string& m) { return m.rfind("display: ", 0) == 0 ? m.substr(9) : m; }
  RunContext& c_;
  int w_, h_;
  bool lost_ = false;
  int64_t nextTryNs_ = 0;
  std::string lastError_;
};

}  // namespace

void renderLoop(RunContext& c) {
  RunShared& sh = c.shared;
  try {
    AllocationWatch watch(sh);
    Renderer r(c);
    ScreenKeeper screen(c);
    FapMessage idle;  // what the screen shows while the camera is away
    while (true) {
      watch.poll();
      if (screen.lost()) {
        if (sh.visionDone.load(std::memory_order_acquire)) break;
        if (watch.offPath(sh.screenAllocations, [&] { return screen.retry(); })) r.screenChanged();
        continue;
      }
      if (!c.messages.take()) {
        if (sh.visionDone.load(std::memory_order_acquire) && !c.messages.take()) break;
        // No camera: keep the screen alive (the idle avatar, 10 frames a second) and say so.
        if (sh.cameraLost.load(std::memory_order_acquire) && monotonicNs() - r.lastShownNs() > 100000000) {
          idleFaps(static_cast<double>(monotonicNs()) * 1e-9, idle.faps);
          idle.calibration = static_cast<CalibrationState>(sh.calibState.load(std::memory_order_relaxed));
          const uint64_t before = threadHeapAllocations();
          try {
            r.show(idle, true);
          } catch (const RenderError& e) {
            watch.offPath(
                sh.screenAllocations, [&] { screen.lose(e); }, before);
          }
          continue;
        }
        std::this_thread::sleep_for(std::chrono::microseconds(300));
        continue;
      }
      const FapMessage& m = c.messages.readSlot();
      int64_t shown = 0;
      const uint64_t before = threadHeapAllocations();
      try {
        shown = r.show(m, false);
      } catch (const RenderError& e) {
        watch.offPath(
            sh.screenAllocations, [&] { screen.lose(e); }, before);  // this frame was not shown
        c.stats.visionDrops.add();
        continue;
      }
      c.stats.latency.add(static_cast<double>(shown - m.captureNs) * 1e-3);
      c.stats.rendered.add();
      sh.renderSeen.store(c.stats.rendered.get(), std::memory_order_release);
      FapRecording& rec = c.recording;
      if (rec.on && rec.faps.frames.size() < rec.faps.frames.capacity()) {
        rec.faps.frames.push_back(m.faps);
        if (rec.csv) rec.times.push_back(m.captureNs);
      }
      // Warm-up: the first second of frames (lazy initialisation in libraries, first calibration).
      if (!sh.warm.load(std::memory_order_relaxed) && c.stats.rendered.get() >= 48) {
        sh.warmTotal.store(heapAllocations(), std::memory_order_relaxed);
        sh.warm.store(true, std::memory_order_release);
      }
    }
    if (c.avatar) c.avatar->release();  // back to the main thread, which destroys it
  } catch (const std::exception& e) {
    sh.fail("render", e);
  }
}

// ---- supervisor: signals, the button, persistence, STATUS, WATCHDOG, the journal -----
namespace {

class Supervisor {
 public:
  Supervisor(RunContext& c, const std::string& calibrationPath, const std::string& personalPath)
      : c_(c), calibrationPath_(calibrationPath), keeper_(c, personalPath) {
    const auto& s = c.service;
    watchdogPeriod_ = std::chrono::microseconds(s.watchdogEnabled() ? s.watchdogUs() / 3 : 1000000);
  }

  // One 50 ms tick; false when the run should end.
  bool tick() {
    RunShared& sh = c_.shared;
    if (!c_.cfg.stallFile.empty() && !sh.stallNow.load(std::memory_order_relaxed) &&
        access(c_.cfg.stallFile.c_str(), F_OK) == 0) {
      // Test-only ([testing] stall_file): the vision stage hangs once this file exists.
      c_.service.log(4,
                     "test fault: " + c_.cfg.stallFile + " exists, the vision stage stalls now ([testing] stall_file)");
      sh.stallNow.store(true, std::memory_order_relaxed);
    }
    if (!signals()) return false;
    button();
    persistCalibration();
    keeper_.poll();
    const int cs = sh.calibState.load(std::memory_order_relaxed);
    const bool lostNow = sh.cameraLost.load(std::memory_order_acquire);
    const bool noDisplay = sh.displayLost.load(std::memory_order_relaxed);
    if (cs != lastCalib_ || lostNow != wasLost_ || noDisplay != wasNoDisplay_) {
      c_.service.status(
          noDisplay ? std::string("no display: reconnecting (the journal says why)")
          : lostNow ? std::string("no camera: ") + c_.source().lostReason() + "; reconnecting"
                    : std::string(calibrationPrompt(static_cast<CalibrationState>(cs), CalibrationReject::None)));
      lastCalib_ = cs;
      wasLost_ = lostNow;
      wasNoDisplay_ = noDisplay;
    }
    const auto now = std::chrono::steady_clock::now();
    if (now - lastTick_ >= watchdogPeriod_) heartbeat(now, cs, lostNow);
    // The source ended and vision has taken every frame it delivered.
    return !(sh.captureDone.load(std::memory_order_acquire) && !sh.cameraLost.load() &&
             sh.visionSeen.load(std::memory_order_acquire) >= c_.stats.captured.get() - c_.stats.captureDrops.get());
  }

 private:
  void requestCalibration(const char* by) {
    c_.service.log(6, std::string("calibration requested (") + by + "): look at the camera and keep still");
    keeper_.forgetFile(by);  // a new visitor: the last one's personal model goes
    if (!c_.commands.tryPush(Command::Calibrate)) c_.service.log(4, "calibration request dropped: the queue is full");
  }
  bool signals() {
    const uint32_t pending = gSignals.exchange(0, std::memory_order_relaxed);
    if (pending == 0) return true;
    const bool stop = pending & (bitOf(SIGINT) | bitOf(SIGTERM));
    if (pending & bitOf(SIGHUP))
      c_.service.log(5, "SIGHUP: the config is read once, at start; restart the service to apply a changed one");
    if ((pending & bitOf(SIGUSR2)) && !stop) keeper_.requestEnrollment("SIGUSR2");
    if ((pending & kForgetBit) && !stop) keeper_.forget("eriface enroll --forget");
    if (pending & bitOf(SIGUSR1)) {
      if (stop)
        c_.service.log(5, "calibration requested (SIGUSR1) while stopping: not taken");
      else
        requestCalibration("SIGUSR1");
    }
    if (stop) {
      c_.service.log(6, std::string("stopping on ") + ((pending & bitOf(SIGTERM)) ? "SIGTERM" : "SIGINT"));
      return false;
    }
    return true;
  }
  void button() {
    GpioButton* b = c_.devices.button.get();
    if (!b) return;
    if (b->gone()) {
      reopenButton();
      return;
    }
    for (ButtonEvent ev; (ev = b->poll(monotonicNs())) != ButtonEvent::None;) {
      if (ev == ButtonEvent::Press) {
        requestCalibration("button");
      } else if (ev == ButtonEvent::DoublePress) {
        keeper_.requestEnrollment("button, double press");
      } else {
        const bool on = !c_.shared.overlayOn.load(std::memory_order_relaxed);
        c_.shared.overlayOn.store(on, std::memory_order_relaxed);
        c_.service.log(6, std::string("debug overlay ") + (on ? "on" : "off") + " (button held)");
      }
    }
  }
  // The button's chip went away: said once in the journal, then a reopen every 5 s until
  // it is back (here on the supervisor's thread: the frame threads never touch the button;
  // the calibration is still there by signal and `eriface calibrate`).
  void reopenButton() {
    const int64_t now = monotonicNs();
    if (!buttonGoneSaid_) {
      buttonLabel_ = c_.devices.button->chipLabel();
      c_.service.log(3, c_.devices.button->describe() +
                            ": the GPIO chip went away (unplugged, or its driver unbound); the button is off, "
                            "retrying every 5 s (eriface calibrate still works)");
      buttonGoneSaid_ = true;
      nextButtonTryNs_ = now + kButtonRetryNs;
      return;
    }
    if (now < nextButtonTryNs_) return;
    nextButtonTryNs_ = now + kButtonRetryNs;
    try {
      std::string how;
      try {
        c_.devices.button = openButton(c_.cfg);
      } catch (const GpioError&) {
        // A chip that comes back is often given another number: the label it had finds it.
        if (buttonLabel_.empty() || buttonLabel_ == c_.cfg.gpioChip) throw;
        c_.devices.button = openButton(c_.cfg, buttonLabel_);
        how = " (found by its label '" + buttonLabel_ + "': it came back under another number)";
      }
      buttonGoneSaid_ = false;
      buttonRetryError_.clear();
      c_.service.log(5, "button back: " + c_.devices.button->describe() + how);
    } catch (const GpioError& e) {
      // Not back yet: why, once (and again if the reason changes).
      if (e.what() != buttonRetryError_) c_.service.log(6, std::string("button not back yet: ") + e.what());
      buttonRetryError_ = e.what();
    }
  }
  std::string buttonRetryError_, buttonLabel_;
  static constexpr int64_t kButtonRetryNs = 5'000'000'000;
  bool buttonGoneSaid_ = false;
  int64_t nextButtonTryNs_ = 0;

  void persistCalibration() {
    const auto rejected = static_cast<CalibrationReject>(
        c_.shared.calibrationRejected.exchange(static_cast<int>(CalibrationReject::None), std::memory_order_relaxed));
    if (rejected != CalibrationReject::None) c_.shared.calibrationsRejected.fetch_add(1, std::memory_order_relaxed);
    if (rejected != CalibrationReject::None)
      c_.service.log(
          4, std::string("calibration rejected: ") + calibrationRejectName(rejected) + " (" +
                 calibrationPrompt(static_cast<CalibrationState>(c_.shared.calibState.load(std::memory_order_relaxed)),
                                   rejected) +
                 ")");
    if (!c_.shared.calibrationReady.load(std::memory_order_acquire)) return;
    const NeutralRecord& r = c_.stage.calibrator().record();
    c_.shared.calibrationsAccepted.fetch_add(1, std::memory_order_relaxed);
    try {
      saveCalibration(calibrationPath_, r);
      c_.service.log(
          5, "calibration accepted (" + std::to_string(r.frames) + " neutral frames), saved to " + calibrationPath_);
    } catch (const CalibrationFileError& e) {
      c_.service.log(3, std::string("calibration accepted but not saved: ") + e.what());
    }
    c_.shared.calibrationReady.store(false, std::memory_order_release);
  }
  void heartbeat(std::chrono::steady_clock::time_point now, int cs, bool lostNow) {
    RunShared& sh = c_.shared;
    const uint64_t v = sh.visionSeen.load(std::memory_order_relaxed);
    const uint64_t attempts = sh.captureAttempts.load(std::memory_order_relaxed);
    // Only when frames advanced, or while the camera is away and capture keeps trying to
    // get it back (a missing camera is not a hung program: restarting would not help).
    if (v != lastVision_ || (lostNow && attempts != lastAttempts_)) c_.service.watchdog();
    lastAttempts_ = attempts;
    const double secs = std::chrono::duration<double>(now - lastTick_).count();
    const double fps = static_cast<double>(c_.stats.rendered.get() - lastRendered_) / secs;
    lastVision_ = v;
    lastRendered_ = c_.stats.rendered.get();
    lastTick_ = now;
    if (now - lastJournal_ < std::chrono::duration<double>(c_.cfg.journalInterval)) return;
    lastJournal_ = now;
    JournalFields jf;
    jf.fps = fps;
    jf.face = lostNow ? "none" : faceStateName(static_cast<FaceState>(sh.faceState.load(std::memory_order_relaxed)));
    jf.camera = lostNow ? "lost" : "ok";
    jf.calibrated = cs == static_cast<int>(CalibrationState::Calibrated);
    // The latency of the frames shown since the last statistics line, not since the start:
    // a tail that comes back an hour in shows as it comes.
    latencyWindow_.advance(c_.stats.latency);
    jf.latencyP50Ms = latencyWindow_.quantile(0.5) * 1e-3;
    jf.latencyP99Ms = latencyWindow_.quantile(0.99) * 1e-3;
    jf.drops = c_.stats.captureDrops.get() + c_.stats.visionDrops.get();
    char line[256];
    std::snprintf(line, sizeof line, "%.1f fps, camera %s, face %s, %s, latency p50 %.0f ms p99 %.0f ms, %llu drops",
                  fps, jf.camera, jf.face, calibrationStateName(static_cast<CalibrationState>(cs)), jf.latencyP50Ms,
                  jf.latencyP99Ms, static_cast<unsigned long long>(jf.drops));
    c_.service.logStats(line, jf);
    if (!c_.cfg.prometheusFile.empty()) writeMetrics(c_, metricsSnapshot(c_, fps, true, &latencyWindow_));
  }

  RunContext& c_;
  std::string calibrationPath_;
  PersonalKeeper keeper_;
  std::chrono::steady_clock::time_point lastTick_ = std::chrono::steady_clock::now(), lastJournal_ = lastTick_;
  std::chrono::microseconds watchdogPeriod_{1000000};
  LatencyWindow latencyWindow_;
  uint64_t lastVision_ = 0, lastRendered_ = 0, lastAttempts_ = 0;
  bool wasLost_ = false, wasNoDisplay_ = false;
  int lastCalib_ = -1;
};

}  // namespace

namespace {

// A fatal signal (a crash: in the project's code or a library's) leaves in the journal the
// faulting address, the instruction's address with the mapping it is in (program or
// library, and the offset for addr2line), then the backtrace, before the process dies as
// it would have (systemd then restarts it). The mapping comes first: unwinding through
// code without unwind tables (a JIT's, Mesa's llvmpipe) can fault again, which ends the
// handler. Only async-signal-safe calls (write, open, read); backtrace() was called once
// at start-up, so that it does not load libgcc here (which allocates).
void writeStr(const char* s) { (void)!::write(2, s, std::strlen(s)); }

void writeHex(uintptr_t v) {
  char b[19] = "0x";
  int n = 2;
  for (int shift = 60; shift >= 0; shift -= 4) {
    const unsigned d = static_cast<unsigned>(v >> shift) & 15u;
    if (d || n > 2 || shift == 0) b[n++] = static_cast<char>(d < 10 ? '0' + d : 'a' + d - 10);
  }
  (void)!::write(2, b, static_cast<size_t>(n));
}

uintptr_t parseHex(const char*& p) {
  uintptr_t v = 0;
  for (;; ++p) {
    const char c = *p;
    const int d = c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1;
    if (d < 0) return v;
    v = v << 4 | static_cast<uintptr_t>(d);
  }
}

// The line of /proc/self/maps whose range holds `pc`, written out as it is.
void writeMappingOf(uintptr_t pc) {
  const int fd = ::open("/proc/self/maps", O_RDONLY | O_CLOEXEC);
  if (fd < 0) return;
  char buf[4096], line[512];
  size_t len = 0;
  for (ssize_t n; (n = ::read(fd, buf, sizeof buf)) > 0;) {
    for (ssize_t i = 0; i < n; ++i) {
      if (buf[i] != '\n') {
        if (len + 1 < sizeof line) line[len++] = buf[i];
        continue;
      }
      line[len] = 0;
      const char* q = line;
      const uintptr_t lo = parseHex(q);
      ++q;
      const uintptr_t hi = parseHex(q);
      if (pc >= lo && pc < hi) {
        writeStr("eriface: in mapping ");
        (void)!::write(2, line, len);
        writeStr("\n");
        ::close(fd);
        return;
      }
      len = 0;
    }
  }
  ::close(fd);
}

uintptr_t programCounter(const void* context) {
  const auto* uc = static_cast<const ucontext_t*>(context);
#if defined(__x86_64__)
  return static_cast<uintptr_t>(uc->uc_mcontext.gregs[REG_RIP]);
#elif defined(__aarch64__)
  return static_cast<uintptr_t>(uc->uc_mcontext.pc);
#elif defined(__arm__)
  return static_cast<uintptr_t>(uc->uc_mcontext.arm_pc);
#else
  (void)uc;
  return 0;
#endif
}

extern "C" void onFatalSignal(int s, siginfo_t* info, void* context) {
  char head[96];
  const int n = std::snprintf(head, sizeof head, "eriface: fatal signal %d (%s) at address ", s, strsignal(s));
  if (n > 0) (void)!::write(2, head, static_cast<size_t>(n));
  writeHex(info ? reinterpret_cast<uintptr_t>(info->si_addr) : 0);
  const uintptr_t pc = context ? programCounter(context) : 0;
  writeStr(", instruction ");
  writeHex(pc);
  writeStr("\n");
  if (pc) writeMappingOf(pc);
  writeStr("eriface: backtrace:\n");
  void* frames[48];
  const int depth = backtrace(frames, 48);
  backtrace_symbols_fd(frames, depth, 2);
  signal(s, SIG_DFL);
  raise(s);
}

[[maybe_unused]] void installFatalSignalHandlers() {  // unused under the sanitizers
  void* warm[2];
  (void)backtrace(warm, 2);
  struct sigaction sa {};
  sa.sa_sigaction = onFatalSignal;
  sa.sa_flags = SA_SIGINFO | SA_RESETHAND | SA_ONSTACK;
  sigemptyset(&sa.sa_mask);
  for (int s : {SIGSEGV, SIGBUS, SIGILL, SIGFPE, SIGABRT}) sigaction(s, &sa, nullptr);
}

}  // namespace

void installSignalHandlers() {
#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
  installFatalSignalHandlers();  // the sanitizers report a crash themselves, better
#endif
  struct sigaction sa {};
  sa.sa_sigaction = onSignal;
  sa.sa_flags = SA_SIGINFO;
  sigemptyset(&sa.sa_mask);
  for (int s : {SIGINT, SIGTERM, SIGUSR1, SIGUSR2, SIGHUP}) sigaction(s, &sa, nullptr);
  // A reader gone from a pipe (a log or --fap-out to a closed pipe) is an EPIPE to report,
  // not a reason to die.
  signal(SIGPIPE, SIG_IGN);
}

MetricsSnapshot metricsSnapshot(const RunContext& c, double fps, bool up, const LatencyWindow* window) {
  const RunShared& sh = c.shared;
  MetricsSnapshot m;
  m.up = up;
  m.version = ERIFACE_VERSION;
  m.model = c.cfg.model;
  m.startTimeS = sh.startWallS;
  m.fps = fps;
  m.latencyP50S = (window ? window->quantile(0.5) : c.stats.latency.quantile(0.5)) * 1e-6;
  m.latencyP99S = (window ? window->quantile(0.99) : c.stats.latency.quantile(0.99)) * 1e-6;
  m.framesCaptured = c.stats.captured.get();
  m.framesShown = c.stats.rendered.get();
  m.dropsVision = c.stats.captureDrops.get();
  m.dropsRender = c.stats.visionDrops.get();
  m.cameraUp = !sh.cameraLost.load(std::memory_order_relaxed) && m.framesCaptured > 0;
  m.faceTracked = static_cast<FaceState>(sh.faceState.load(std::memory_order_relaxed)) == FaceState::Tracking;
  m.calibrated =
      static_cast<CalibrationState>(sh.calibState.load(std::memory_order_relaxed)) == CalibrationState::Calibrated;
  m.personalModel = c.stage.personal().active();
  m.calibrationsAccepted = sh.calibrationsAccepted.load(std::memory_order_relaxed);
  m.calibrationsRejected = sh.calibrationsRejected.load(std::memory_order_relaxed);
  m.cameraLosses = sh.cameraLosses.load(std::memory_order_relaxed);
  m.enrollmentsDone = sh.enrollmentsDone.load(std::memory_order_relaxed);
  m.enrollmentsFailed = sh.enrollmentsFailed.load(std::memory_order_relaxed);
  return m;
}

void writeMetrics(RunContext& c, const MetricsSnapshot& m) {
  try {
    writeFileAtomically(c.cfg.prometheusFile, formatPrometheus(m), 0644, false);
    if (c.shared.metricsFailing) c.service.log(5, "metrics: " + c.cfg.prometheusFile + " written again");
    c.shared.metricsFailing = false;
  } catch (const StorageError& e) {
    if (!c.shared.metricsFailing)
      c.service.log(4, std::string("metrics not written ([stats] prometheus_file): ") + e.what() +
                           "; the service goes on, and says when they are written again");
    c.shared.metricsFailing = true;
  }
}

void supervise(RunContext& c, const std::string& calibrationPath, const std::string& personalPath) {
  Supervisor s(c, calibrationPath, personalPath);
  AllocationWatch watch(c.shared, c.shared.supervisorAllocations);
  while (!c.shared.stop.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    watch.poll();
    if (!s.tick()) break;
  }
}

}  // namespace eriface
