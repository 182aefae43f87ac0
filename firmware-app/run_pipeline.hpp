// `eriface run`'s pipeline: what its threads share and the loop each one runs.
//
//   capture ──frame ring──► vision ──FAP mailbox──► render
//                              ▲
//   signals / button / `eriface calibrate` ─┘ (command queue)   supervisor (main thread)
//
// No arrow ever makes its writer wait. Frames go through a ring of four
// (pipeline/frame_ring.hpp): a burst of two (a capture thread held off reads the queued
// buffers back to back) is processed in full, a longer backlog is skipped to the newest.
// FAPs go through a triple buffer (pipeline/mailbox.hpp): the render takes the newest.
// A slow stage drops frames (counted) instead of queueing latency. Everything here is
// allocated before the threads start.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>
#include <string>
#include <vector>

#include "config.hpp"
#include "devices.hpp"
#include "fap/fap_frame.hpp"
#include "pipeline/frame_ring.hpp"
#include "pipeline/mailbox.hpp"
#include "pipeline/spsc_queue.hpp"
#include "pipeline/stats.hpp"
#include "pipeline/vision_stage.hpp"
#include "render/avatar_screen.hpp"
#include "render/debug_overlay.hpp"
#include "service/metrics.hpp"
#include "service/service.hpp"
#include "storage/storage.hpp"

namespace eriface {

enum class Command : uint8_t { Calibrate, Enroll, Forget };

// A camera faster than this is thinned to kVisionFps in the capture thread (a 60 fps
// camera would otherwise cost the vision thread 2.5 times the work for no better avatar;
// a Raspberry Pi core could not keep up). 25 and 30 fps cameras are taken whole.
inline constexpr double kVisionFps = 24, kThinAboveFps = 31;

struct RunStats {
  // captured: frames handed to vision; skipped: frames of a camera faster than kThinAboveFps
  // left out to hold the vision rate at kVisionFps (not drops: no stage missed them).
  Counter captured, skipped, captureDrops, visionFrames, visionDrops, rendered, estimated;
  Counter faceTracking, faceLost, faceSearching;
  LatencyHistogram latency, visionCost, renderCost;
};

// The state the threads share besides the mailboxes and the command queue. Each field is
// written by one thread (named first) and read by the others named.
//
// Memory order, once for all: a flag that tells another thread it may now read data the
// writer filled in (captureDone: the last frame is published; calibrationReady: the
// calibrator's record is complete; visionDone; warm: the warm-up total is stored) is stored
// with release and loaded with acquire. The frame counters that pace the lossless mode
// (visionSeen, renderSeen) are release / acquire too, so a stage that waits on them sees
// the other's work done. Everything else is a state or a count shown to people (the
// journal, the screen, the statistics), where a value a frame late is harmless: relaxed.
struct RunShared {
  std::atomic<bool> stop{false};              // supervisor, any failing stage -> all: stop now
  std::atomic<bool> captureDone{false};       // capture -> vision, supervisor: the source ended
  std::atomic<bool> cameraLost{false};        // capture -> render, supervisor: the camera is away
  std::atomic<uint64_t> captureAttempts{0};   // capture -> supervisor: reads returned (alive)
  std::atomic<uint64_t> cameraLosses{0};      // capture -> report
  std::atomic<uint64_t> cameraReturns{0};     // capture -> report
  std::atomic<bool> displayLost{false};       // render -> supervisor (STATUS): the screen is away
  std::atomic<uint64_t> displayLosses{0};     // render -> report
  std::atomic<uint64_t> displayReturns{0};    // render -> report
  std::atomic<uint64_t> visionSeen{0};        // vision -> capture (lossless), supervisor (watchdog, end)
  std::atomic<bool> calibrationReady{false};  // vision sets, supervisor clears: save the record
  // vision sets (a CalibrationReject, why the last calibration was refused), supervisor
  // takes it (exchange with None) and writes the journal line: the vision thread neither
  // formats text nor calls the journal, both of which allocate.
  std::atomic<int> calibrationRejected{0};
  std::atomic<int> calibState{0};  // vision -> render (no camera), supervisor: CalibrationState
  // vision sets (an EnrollmentEnd, how the enrollment ended; release: the recorder is
  // complete), supervisor takes it (exchange with Running, acquire).
  std::atomic<int> enrollEnded{0};
  std::atomic<bool> fitBusy{false};     // supervisor -> vision: a fit reads the recorder; no new enrollment
  std::atomic<int> faceState{0};        // vision -> supervisor: FaceState
  std::atomic<bool> visionDone{false};  // supervisor -> render: vision has stopped
  std::atomic<uint64_t> renderSeen{0};  // render -> vision (lossless): frames shown
  std::atomic<bool> overlayOn{false};   // supervisor (long press) -> vision, render
  std::atomic<bool> stallNow{false};    // supervisor -> vision: test-only [testing] stall_file
  // Heap allocations of the frame threads after warm-up: render sets `warm` after the first
  // 48 shown frames (and stores the process's total in warmTotal first); each frame thread
  // then notes its own count and adds what it allocated since when it ends.
  std::atomic<bool> warm{false};
  std::atomic<uint64_t> warmTotal{0};
  std::atomic<uint64_t> frameThreadAllocations{0};
  // The same for the supervisor (main) thread and the personal model's fit thread: what they
  // allocate (journal lines, a calibration's bytes on its way to the file, the fit's
  // matrices) is off the frame path, counted apart so that the total is accounted for.
  std::atomic<uint64_t> supervisorAllocations{0}, fitAllocations{0};
  // The render thread's while it makes the screen again after the display went away.
  std::atomic<uint64_t> screenAllocations{0};
  // Supervisor -> the metrics file (and main, which writes the last one after the threads).
  std::atomic<uint64_t> calibrationsAccepted{0}, calibrationsRejected{0};
  std::atomic<uint64_t> enrollmentsDone{0}, enrollmentsFailed{0};
  bool metricsFailing = false;  // the last write failed (said once in the journal)
  const double startWallS = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();

  // The first stage that failed, for the way out (the only lock, taken once).
  void fail(const char* stage, const std::exception& e);
  std::string failure() const;

 private:
  mutable std::mutex failureMutex_;
  std::string failure_;
};

// The FAPs shown, kept for --fap-out (room reserved at start-up; frames beyond it are not kept).
struct FapRecording {
  bool on = false, csv = false;  // csv: with each frame's capture time (CLOCK_MONOTONIC)
  FapSequence faps;
  std::vector<int64_t> times;
};

// Makes the screen and the avatar on it again, as at start-up, after the display went away
// (a KMS device unplugged or its driver unbound). Throws (RenderError, or the avatar
// file's error) while there is no display to open.
using ScreenOpener = std::function<std::unique_ptr<AvatarScreen>()>;

// Everything the loops use, wired once by runRun().
struct RunContext {
  RunContext(const Config& cfg_, Service& service_, Devices& devices_, VisionStage& stage_,
             std::unique_ptr<AvatarScreen>& avatar_, DebugOverlay& layer_, cv::VideoWriter& writer_,
             FapRecording& recording_, int maxFrames_, bool lossless_)
      : cfg(cfg_),
        service(service_),
        devices(devices_),
        stage(stage_),
        avatar(avatar_),
        layer(layer_),
        writer(writer_),
        recording(recording_),
        maxFrames(maxFrames_),
        lossless(lossless_) {}
  const Config& cfg;
  Service& service;
  Devices& devices;
  VisionStage& stage;
  // Null with --display none. The render thread's once the threads run: it makes it again
  // (reopenScreen) when the display went away and came back.
  std::unique_ptr<AvatarScreen>& avatar;
  ScreenOpener reopenScreen;  // empty: a display error ends the run (headless EGL)
  DebugOverlay& layer;        // the prompt or the debug overlay over the avatar
  cv::VideoWriter& writer;    // --record (else not opened)
  FapRecording& recording;
  int maxFrames;  // 0: until the source ends or a signal
  bool lossless;  // --free-run on a file: stages wait for each other, nothing dropped
  // Eight slots: a burst of up to six frames (250 ms at 24 fps) is processed in full. Four
  // (a burst of two) lost two frames in an hour's soak on an idle machine (llvmpipe renders
  // on the same two cores here); eight lost none. The catch-up is quick (the vision stage
  // takes about 5 ms a frame here). Nine frames of pixels: 0.7 MB at 320 x 240, 2.8 MB at
  // 640 x 480.
  FrameRing<GreyFrame, 8> frames;
  Mailbox<FapMessage> messages;
  SpscQueue<Command, 16> commands;
  RunStats stats;
  RunShared shared;
  FrameSource& source() const { return *devices.source; }
};

// SIGINT, SIGTERM (stop), SIGUSR1 (calibrate), SIGUSR2 (enroll; with the value
// kForgetSignalValue from sigqueue: forget the personal model) and SIGHUP (said to be
// without effect) are noted for the supervisor, all that arrived; SIGPIPE is ignored. Installed
// first thing, so a signal during start-up (the model, the synthetic render) is kept.
void installSignalHandlers();
inline constexpr int kForgetSignalValue = 2;
void captureLoop(RunContext& c);
void visionLoop(RunContext& c);
void renderLoop(RunContext& c);
// The main thread: signals, the button, saving an accepted calibration, STATUS, WATCHDOG,
// the journal's statistics line; returns when the run should end.
void supervise(RunContext& c, const std::string& calibrationPath, const std::string& personalPath);
// The statistics as Prometheus metrics ([stats] prometheus_file), `fps` over the last
// interval; written atomically (not fsynced: they are replaced every interval). A failed
// write is said once in the journal (and again once it works) and the run goes on.
// `window`: the latency quantiles of the last statistics interval; null: since the start.
MetricsSnapshot metricsSnapshot(const RunContext& c, double fps, bool up, const LatencyWindow* window = nullptr);
void writeMetrics(RunContext& c, const MetricsSnapshot& m);

}  // namespace eriface
