// `eriface run`: the device pipeline, wired. The configuration is resolved, the devices,
// the model and the vision stage are opened, every buffer is allocated, then
//
//   capture ──frame mailbox──► vision ──FAP mailbox──► render      (run_threads.cpp)
//
// run on their own threads while this one supervises, and a report ends the run.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <bitset>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <thread>

#include "avatar/gltf_view.hpp"
#include "cascade/cascade_file.hpp"
#include "cli_error.hpp"
#include "commands.hpp"
#include "eri/model.hpp"
#include "fap/fap_file.hpp"
#include "render/avatar_view.hpp"
#include "run_enroll.hpp"
#include "run_pipeline.hpp"
#include "util/alloc_count.hpp"

namespace eriface {
namespace {

// Proves a folder writable by making (and removing) a file in it: access() says yes to root
// everywhere, /proc included.
void probeWritable(const std::filesystem::path& dir, const std::string& what) {
  std::string name = (dir / ".eriface-probe-XXXXXX").string();
  const int fd = mkstemp(name.data());
  if (fd < 0) throw UsageError(what + ": cannot write in " + dir.string() + ": " + std::strerror(errno));
  ::close(fd);
  ::unlink(name.c_str());
}

// The run's outputs are checked before anything starts: a run whose results cannot be
// written is refused at once, not found out after an hour (and never ends in exit 0).
void checkOutputs(const RunOptions& opt, const Config& cfg) {
  namespace fs = std::filesystem;
  for (const auto& [path, flag] :
       {std::pair{opt.statsJson, "--stats-json"}, std::pair{opt.fapOut, "--fap-out"}, std::pair{opt.record, "--record"},
        std::pair{opt.pidFile, "--pid-file"}, std::pair{cfg.prometheusFile, "[stats] prometheus_file"}}) {
    if (path.empty()) continue;
    const std::string what = std::string(flag) + " " + path;
    std::error_code ec;
    if (fs::is_directory(path, ec)) throw UsageError(what + ": is a folder; give the path of a file to write");
    fs::path parent = fs::path(path).parent_path();
    if (parent.empty()) parent = ".";
    fs::create_directories(parent, ec);
    if (!fs::is_directory(parent, ec)) throw UsageError(what + ": " + parent.string() + " is not a folder");
    probeWritable(parent, what);
  }
  const std::string what = "state_dir " + cfg.stateDir + " (where the calibration is saved; --state-dir)";
  if (cfg.stateDir.empty()) throw UsageError("state_dir must not be empty (--state-dir or [calibration] state_dir)");
  std::error_code ec;
  if (fs::exists(cfg.stateDir, ec) && !fs::is_directory(cfg.stateDir, ec)) throw UsageError(what + ": is not a folder");
  fs::create_directories(cfg.stateDir, ec);
  if (ec) throw UsageError(what + ": cannot be made: " + ec.message());
  probeWritable(cfg.stateDir, what);
}

// Defaults < config file < command line.
Config resolveConfig(const RunOptions& opt) {
  Config cfg;
  if (!opt.config.empty())
    cfg = loadConfig(opt.config);
  else if (std::filesystem::exists(kDefaultConfigPath))
    cfg = loadConfig(kDefaultConfigPath);
  if (!opt.source.empty()) cfg.source = opt.source;
  if (!opt.display.empty()) cfg.display = opt.display;
  if (!opt.model.empty()) cfg.model = opt.model;
  if (!opt.avatar.empty()) cfg.avatarFile = opt.avatar;
  if (cfg.model.empty()) cfg.model = defaultModelPath();
  if (!opt.stateDir.empty()) cfg.stateDir = opt.stateDir;
  if (opt.calibrateFromStart) cfg.calibrateFromStart = true;
  if (opt.enrollFromStart) cfg.enrollFromStart = true;
  if (opt.freeRun) cfg.freeRun = true;
  if (opt.overlay) cfg.overlay = true;
  return cfg;
}

VisionParams visionParams(const Config& cfg, double fps) {
  VisionParams p;
  p.filter.minCutoff = static_cast<float>(cfg.minCutoff);
  p.filter.beta = static_cast<float>(cfg.beta);
  p.eyelidBeta = static_cast<float>(cfg.eyelidBeta);
  // The calibration is a time, not a count: [calibration] frames is the count at 24 fps
  // (one second by default), the same second at a slower camera (at least 4 frames: a
  // 5 fps camera takes 5), never more frames than configured at a faster one (the capture
  // thread thins those to 24 fps anyway). Stillness is a speed: the motion allowed per
  // frame grows with the time between frames.
  const double visionFps = fps > kThinAboveFps ? kVisionFps : fps;  // what the vision stage sees
  const double rate = std::clamp(fps, 1.0, kVisionFps);
  p.calibration.frames =
      std::clamp(static_cast<int>(std::lround(cfg.calibrationFrames * rate / kVisionFps)), 4, cfg.calibrationFrames);
  p.calibration.maxMotion *= static_cast<float>(kVisionFps / rate);
  p.calibration.timeoutFrames = static_cast<int>(cfg.calibrationTimeout * visionFps);
  p.fps = visionFps;
  p.enrollment = makeEnrollmentPlan(cfg.enrollmentSteps, cfg.enrollmentHold);
  return p;
}

// The saved calibration, unless the run calibrates from the start: what the start-up line says.
std::string adoptSavedCalibration(const Config& cfg, const std::string& path, const CanonicalGeometry& g,
                                  VisionStage& stage) {
  if (cfg.calibrateFromStart) return "calibrating from the start of the source";
  try {
    stage.adoptCalibration(loadCalibration(path, g));
    return "calibration loaded from " + path;
  } catch (const CalibrationFileError& e) {
    return std::string(e.what()) + "; waiting for a calibration";
  } catch (const CalibrationError& e) {
    return path + ": " + e.what() + "; waiting for a calibration";
  }
}

// `file`: the [avatar] file, read before the slower start-up steps (a broken one stops the
// start at once); none: the built-in head.
std::unique_ptr<AvatarScreen> openAvatar(const Config& cfg, Devices& d, std::optional<GltfAvatar> fileAvatar) {
  if (cfg.display == "none") return nullptr;
  std::unique_ptr<AvatarScreen> avatar;
  if (fileAvatar) {
    GltfAvatar file = std::move(*fileAvatar);
    const GltfDrive drive = gltfDriveNamed(cfg.avatarScheme);
    if (d.screen) {
      d.screen->bind();
      avatar = std::make_unique<GltfView>(std::move(file), std::move(d.screen), drive);
    } else {
      avatar = std::make_unique<GltfView>(std::move(file), cfg.width, cfg.height, 1, drive);
    }
  } else {
    AvatarParams look;
    look.headRows = cfg.headRows;
    look.headCols = cfg.headCols;
    if (d.screen) {
      d.screen->bind();
      avatar = std::make_unique<AvatarView>(look, std::move(d.screen));
    } else {
      avatar = std::make_unique<AvatarView>(look, cfg.width, cfg.height, 2);
    }
  }
  avatar->release();  // the render thread binds it
  return avatar;
}

// Test-only fault injection ([testing] display_lost_after_frames, display_lost_for_s): a
// headless screen that fails as a KMS display whose device went away does (the page flip
// fails), and a display that cannot be opened again for a while, then can.
struct DisplayFault {
  int afterFrames = 0;
  int64_t forNs = 0;
  std::shared_ptr<std::atomic<int64_t>> lostAt = std::make_shared<std::atomic<int64_t>>(0);
};

class LosingTarget final : public RenderTarget {
 public:
  LosingTarget(std::unique_ptr<RenderTarget> t, DisplayFault f) : t_(std::move(t)), f_(std::move(f)) {}
  int width() const override { return t_->width(); }
  int height() const override { return t_->height(); }
  int fbWidth() const override { return t_->fbWidth(); }
  int fbHeight() const override { return t_->fbHeight(); }
  void bind() override { t_->bind(); }
  void release() override { t_->release(); }
  int64_t finish(std::span<uint8_t> rgba) override {
    if (++frames_ > f_.afterFrames) {
      f_.lostAt->store(monotonicNs());
      throw RenderError("display: page flip failed: No such device (test: [testing] display_lost_after_frames)");
    }
    return t_->finish(rgba);
  }
  bool readsBack() const override { return t_->readsBack(); }
  std::string describe() const override { return t_->describe() + " (test: loses its display)"; }

 private:
  std::unique_ptr<RenderTarget> t_;
  DisplayFault f_;
  int frames_ = 0;
};

// What run draws on after a display came back: the screen opened as at start-up and the
// avatar made again on it (the avatar file read again). Empty where a render error is not
// a display going away (headless EGL).
ScreenOpener screenOpener(const Config& cfg, const DeviceKinds& kinds, const DisplayFault& fault) {
  if (kinds.kms)
    return [&cfg] {
      Devices d;
      d.screen = std::make_unique<KmsDisplay>(KmsOptions{cfg.kmsDevice, cfg.kmsConnector, cfg.kmsMode});
      std::optional<GltfAvatar> file;
      if (!cfg.avatarFile.empty()) file = loadGltfAvatar(cfg.avatarFile);
      return openAvatar(cfg, d, std::move(file));
    };
  if (fault.afterFrames <= 0) return {};
  return [&cfg, fault] {
    if (monotonicNs() - fault.lostAt->load() < fault.forNs)
      throw RenderError("display: no KMS device with a connected screen (test: [testing] display_lost_for_s)");
    Devices d;
    std::optional<GltfAvatar> file;
    if (!cfg.avatarFile.empty()) file = loadGltfAvatar(cfg.avatarFile);
    return openAvatar(cfg, d, std::move(file));
  };
}

// The pid file `eriface calibrate` reads: written once the threads run, removed when the
// run ends however it ends (a stale one would name whatever process gets the pid next).
class PidFile {
 public:
  explicit PidFile(const RunOptions& opt) : path_(opt.pidFile) {
    if (path_.empty() && std::getenv("RUNTIME_DIRECTORY"))  // systemd's RuntimeDirectory=
      path_ = (std::filesystem::path(std::getenv("RUNTIME_DIRECTORY")) / "eriface.pid").string();
  }
  void write() {
    if (path_.empty()) return;
    writeFileAtomically(path_, std::to_string(getpid()) + '\n');
    written_ = true;
  }
  ~PidFile() {
    if (!written_) return;
    // Only our own: another instance may have written the same path since.
    std::ifstream in(path_);
    long pid = 0;
    if (!(in >> pid) || pid != static_cast<long>(getpid())) return;
    std::error_code ec;
    std::filesystem::remove(path_, ec);
  }
  PidFile(const PidFile&) = delete;
  PidFile& operator=(const PidFile&) = delete;

 private:
  std::string path_;
  bool written_ = false;
};

// capture_ns,fap3,fap4,...: one row per displayed frame, a column for each FAP any frame set.
void writeFapCsv(const std::string& path, const FapSequence& seq, const std::vector<int64_t>& times) {
  std::bitset<kNumFaps + 1> used;
  for (const FapFrame& f : seq.frames) used |= f.mask;
  std::ostringstream out;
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
  writeFileAtomically(path, out.str());
}

// The end of a run: the FAPs, the statistics JSON and the summary lines.
void report(const RunOptions& opt, RunContext& c, double secs) {
  const RunStats& st = c.stats;
  const RunShared& sh = c.shared;
  const uint64_t allocAfterWarm = sh.frameThreadAllocations.load();
  const uint64_t allocAfterWarmAll = sh.warm.load() ? heapAllocations() - sh.warmTotal.load() : 0;
  int rCount = 0;
  const double meanR = c.stage.meanR(rCount);
  if (c.recording.on) {
    if (c.recording.csv)
      writeFapCsv(opt.fapOut, c.recording.faps, c.recording.times);
    else
      writeFileAtomically(opt.fapOut, formatFap(c.recording.faps));
  }
  const double fps = static_cast<double>(st.rendered.get()) / secs;
  if (!opt.statsJson.empty()) {
    const Config& cfg = c.cfg;
    nlohmann::json j = {
        {"source", cfg.source},
        {"display", cfg.display},
        {"model", cfg.model},
        {"seconds", secs},
        {"frames_captured", st.captured.get()},
        {"frames_skipped", st.skipped.get()},
        {"frames_processed", st.visionFrames.get()},
        {"frames_estimated", st.estimated.get()},
        {"frames_displayed", st.rendered.get()},
        {"fps",
         {{"capture", static_cast<double>(st.captured.get()) / secs},
          {"vision", static_cast<double>(st.visionFrames.get()) / secs},
          {"display", fps}}},
        {"dropped", {{"vision", st.captureDrops.get()}, {"render", st.visionDrops.get()}}},
        {"latency_ms",
         {{"p50", st.latency.quantile(0.5) * 1e-3},
          {"p99", st.latency.quantile(0.99) * 1e-3},
          {"max", st.latency.max() * 1e-3}}},
        {"vision_ms",
         {{"p50", st.visionCost.quantile(0.5) * 1e-3},
          {"p99", st.visionCost.quantile(0.99) * 1e-3},
          {"max", st.visionCost.max() * 1e-3}}},
        {"render_ms",
         {{"p50", st.renderCost.quantile(0.5) * 1e-3},
          {"p99", st.renderCost.quantile(0.99) * 1e-3},
          {"max", st.renderCost.max() * 1e-3}}},
        {"face_frames",
         {{"tracking", st.faceTracking.get()}, {"lost", st.faceLost.get()}, {"searching", st.faceSearching.get()}}},
        {"calibration", calibrationStateName(c.stage.calibrator().state())},
        {"camera", {{"lost", sh.cameraLosses.load()}, {"back", sh.cameraReturns.load()}}},
        {"screen", {{"lost", sh.displayLosses.load()}, {"back", sh.displayReturns.load()}}},
        {"allocations_after_warmup", allocAfterWarm},
        {"allocations_after_warmup_all_threads", allocAfterWarmAll},
        {"allocations_after_warmup_by_thread",
         {{"frame_threads", allocAfterWarm},
          {"supervisor", sh.supervisorAllocations.load()},
          {"fit", sh.fitAllocations.load()},
          {"screen_reopened", sh.screenAllocations.load()},
          {"shutdown_and_other",
           allocAfterWarmAll -
               std::min(allocAfterWarmAll, allocAfterWarm + sh.supervisorAllocations.load() + sh.fitAllocations.load() +
                                               sh.screenAllocations.load())}}},
        {"mean_r_vs_truth", meanR},
        {"faps_scored", rCount}};
    writeFileAtomically(opt.statsJson, j.dump(1) + '\n');
  }
  std::printf(
      "eriface run: %llu frames displayed in %.1f s: %.1f frames per second; dropped %llu (vision) %llu "
      "(render); %llu heap allocations after warm-up\n",
      static_cast<unsigned long long>(st.rendered.get()), secs, fps,
      static_cast<unsigned long long>(st.captureDrops.get()), static_cast<unsigned long long>(st.visionDrops.get()),
      static_cast<unsigned long long>(allocAfterWarm));
  if (rCount > 0)
    std::printf("eriface run: estimated FAPs against the synthetic truth: mean Pearson r %.3f over %d FAPs\n", meanR,
                rCount);
  if (!opt.record.empty()) std::printf("eriface run: avatar video %s\n", opt.record.c_str());
  if (!opt.fapOut.empty()) std::printf("eriface run: FAPs %s\n", opt.fapOut.c_str());
}

// A clip calibrated from its start whose neutral face was never taken (too short, no face,
// moving): its expression FAPs are measured against no neutral face, or one from before,
// which is not what was asked. Said after the outputs are written; false: the run fails.
bool calibratedFromStart(const Config& cfg, const DeviceKinds& kinds, RunContext& c) {
  if (!cfg.calibrateFromStart || !kinds.file || c.shared.calibrationsAccepted.load() > 0) return true;
  const Calibrator& cal = c.stage.calibrator();
  std::string why;
  if (cal.state() == CalibrationState::Collecting)
    why = "the clip ended after " + std::to_string(c.stats.visionFrames.get()) +
          (c.stats.visionFrames.get() == 1 ? " frame" : " frames") + ", with " + std::to_string(cal.collected()) +
          " of the " + std::to_string(cfg.calibrationFrames) + " neutral frames collected";
  else
    why = std::string("it was rejected (") + calibrationRejectName(cal.lastReject()) + ")";
  std::fprintf(stderr,
               "eriface run: the calibration from the start did not finish: %s; the expression FAPs written are "
               "not measured against this person's neutral face (give a clip that opens with at least %d frames "
               "of a still, neutral face; a still photograph is one frame: label and evaluate stills with "
               "eriface-tools label and eval)\n",
               why.c_str(), cfg.calibrationFrames);
  return false;
}

}  // namespace

int runRun(const RunOptions& opt, SynthOpener synth) {
  installSignalHandlers();
  Config cfg = resolveConfig(opt);
  checkOutputs(opt, cfg);
  const DeviceKinds kinds = deviceKinds(cfg);
  if (!opt.record.empty() && cfg.display != "headless")
    throw UsageError("--record needs --display headless (the screen's picture is not read back)");
  Service service;

  // ---- start-up: everything is allocated here ---------------------------------------
  Devices devices = openDevices(cfg, kinds);
  EriModel model;
  try {
    model = readModelFile(cfg.model);
  } catch (const std::exception& e) {
    throw UsageError(std::string(e.what()) + " (set [model] path or --model)");
  }
  std::optional<GltfAvatar> fileAvatar;
  if (!cfg.avatarFile.empty() && cfg.display != "none") fileAvatar = loadGltfAvatar(cfg.avatarFile);
  finishSource(devices, cfg, kinds, opt.frames, synth);
  FrameSource& source = *devices.source;
  LbpCascade cascade;
  try {
    cascade = loadLbpCascade(kDefaultFaceCascade);
  } catch (const CascadeError& e) {
    throw std::runtime_error(std::string(e.what()) + " (install Debian's opencv-data)");
  }
  VisionStage stage(model, cascade, source.width(), source.height(), visionParams(cfg, source.fps()));
  const std::string calibrationPath = (std::filesystem::path(cfg.stateDir) / kCalibrationFileName).string();
  const std::string calibrationNote = adoptSavedCalibration(cfg, calibrationPath, model.geometry, stage);
  const std::string personalPath = (std::filesystem::path(cfg.stateDir) / kPersonalFileName).string();
  const std::string personalNote = PersonalKeeper::loadAtStart(cfg, personalPath, stage);
  DisplayFault displayFault{cfg.displayLostAfterFrames, static_cast<int64_t>(cfg.displayLostForS * 1e9)};
  if (displayFault.afterFrames > 0 && cfg.display == "headless")
    devices.screen = std::make_unique<LosingTarget>(
        std::make_unique<HeadlessEgl>(cfg.width, cfg.height, cfg.avatarFile.empty() ? 2 : 1), displayFault);
  std::unique_ptr<AvatarScreen> avatar = openAvatar(cfg, devices, std::move(fileAvatar));
  const int screenW = avatar ? avatar->width() : cfg.width, screenH = avatar ? avatar->height() : cfg.height;
  DebugOverlay layer(screenW, screenH, model.geometry, model.mask);
  cv::VideoWriter writer;
  if (!opt.record.empty()) {
    writer.open(opt.record, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), source.fps(), cv::Size(screenW, screenH));
    if (!writer.isOpened()) throw std::runtime_error(opt.record + ": cannot open for writing an MJPG video");
  }
  // Room for an hour at 24 fps when the run has no end (frames beyond it are not written).
  // A .csv keeps each frame's capture time (CLOCK_MONOTONIC) beside its FAPs, so a test can
  // line the estimates up with what the camera was shown; a .fap is the MPEG-4 text format.
  FapRecording recording;
  recording.on = !opt.fapOut.empty();
  recording.csv = opt.fapOut.size() > 4 && opt.fapOut.compare(opt.fapOut.size() - 4, 4, ".csv") == 0;
  recording.faps.name = "eriface_run";
  recording.faps.fps = source.fps();
  if (recording.on) {
    recording.faps.frames.reserve(static_cast<size_t>(opt.frames > 0 ? opt.frames : 86400));
    if (recording.csv) recording.times.reserve(recording.faps.frames.capacity());
  }
  // --free-run on a file is offline processing: nothing may be dropped, so each stage waits
  // for the next one to take its value (a live source never waits).
  const bool lossless = kinds.file && cfg.freeRun;
  RunContext c(cfg, service, devices, stage, avatar, layer, writer, recording, opt.frames, lossless);
  c.reopenScreen = screenOpener(cfg, kinds, displayFault);
  // Said before the threads start: from then on the screen is the render thread's.
  const std::string startLine = "source " + source.describe() + ", display " +
                                (avatar ? avatar->target().describe() : cfg.display) +
                                (avatar ? ", avatar " + avatar->describe() : std::string()) + ", model " + cfg.model +
                                " (" + std::to_string(stage.faps().size()) + " FAPs)" +
                                (devices.button ? ", button " + devices.button->describe() : std::string()) + "; " +
                                calibrationNote + "; " + personalNote;
  c.frames.forEachSlot([&](GreyFrame& f) {
    f.pixels.assign(static_cast<size_t>(source.width()) * static_cast<size_t>(source.height()), 0);
  });
  c.messages.forEachSlot([&](FapMessage& m) { stage.sizeMessage(m); });
  c.shared.overlayOn.store(cfg.overlay);
  c.shared.calibState.store(static_cast<int>(stage.calibrator().state()));
  if (cfg.calibrateFromStart) c.commands.tryPush(Command::Calibrate);
  if (cfg.enrollFromStart) c.commands.tryPush(Command::Enroll);

  // ---- the threads ------------------------------------------------------------------
  std::thread capture(captureLoop, std::ref(c));
  std::thread vision(visionLoop, std::ref(c));
  std::thread render(renderLoop, std::ref(c));
  PidFile pidFile(opt);
  try {
    pidFile.write();
  } catch (const std::exception& e) {
    service.log(3, std::string("pid file: ") + e.what() + " (eriface calibrate cannot reach this run)");
  }
  service.log(6, startLine);
  service.ready(std::string(calibrationPrompt(stage.calibrator().state(), CalibrationReject::None)));
  const auto start = std::chrono::steady_clock::now();
  if (!cfg.prometheusFile.empty()) writeMetrics(c, metricsSnapshot(c, 0, true));
  supervise(c, calibrationPath, personalPath);
  service.stopping();
  c.shared.stop.store(true);
  capture.join();
  vision.join();
  c.shared.visionDone.store(true, std::memory_order_release);
  render.join();
  if (c.shared.calibrationReady.load(std::memory_order_acquire)) {
    saveCalibration(calibrationPath, stage.calibrator().record());
    c.shared.calibrationsAccepted.fetch_add(1, std::memory_order_relaxed);
  }
  if (!cfg.prometheusFile.empty()) {
    // The last file: eriface_up 0 and the run's final counts (those of --stats-json).
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    writeMetrics(c, metricsSnapshot(c, secs > 0 ? static_cast<double>(c.stats.rendered.get()) / secs : 0, false));
  }
  if (const std::string failure = c.shared.failure(); !failure.empty()) {
    service.log(3, failure);
    throw std::runtime_error(failure);
  }
  report(opt, c, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  return calibratedFromStart(cfg, kinds, c) ? 0 : 1;
}

namespace {

// The running eriface the pid file names (checked: a stale file may name any process).
pid_t runningInstance(const std::string& pidFile) {
  std::ifstream in(pidFile);
  long pid = 0;
  if (!(in >> pid) || pid <= 1)
    throw UsageError(pidFile + ": no running eriface found (start it with --pid-file, or the service writes " +
                     std::string(kDefaultPidFile) + ")");
  // The pid must still be eriface's: a pid file a killed run left behind may name any process.
  std::ifstream comm("/proc/" + std::to_string(pid) + "/comm");
  std::string name;
  if (!std::getline(comm, name))
    throw UsageError(pidFile + ": process " + std::to_string(pid) +
                     " is not running (a stale pid file: is eriface running?)");
  if (name != "eriface" && name != "eriface-tools")
    throw UsageError(pidFile + ": process " + std::to_string(pid) + " is '" + name +
                     "', not eriface (a stale pid file: is eriface running?); nothing was signalled");
  return static_cast<pid_t>(pid);
}

[[noreturn]] void signalFailed(pid_t pid, const std::string& pidFile) {
  throw std::runtime_error("cannot signal process " + std::to_string(pid) + " from " + pidFile + ": " +
                           std::strerror(errno) + " (is it still running? are you allowed to signal it?)");
}

}  // namespace

int runCalibrate(const std::string& pidFile) {
  const pid_t pid = runningInstance(pidFile);
  if (::kill(pid, SIGUSR1) != 0) signalFailed(pid, pidFile);
  std::printf("eriface calibrate: asked process %ld to calibrate: look at the camera with a neutral face\n",
              static_cast<long>(pid));
  return 0;
}

int runEnroll(const std::string& pidFile, bool forget) {
  const pid_t pid = runningInstance(pidFile);
  if (forget) {
    union sigval v {};
    v.sival_int = kForgetSignalValue;
    if (::sigqueue(pid, SIGUSR2, v) != 0) signalFailed(pid, pidFile);
    std::printf("eriface enroll: asked process %ld to forget the personal model (the generic model from now on)\n",
                static_cast<long>(pid));
    return 0;
  }
  if (::kill(pid, SIGUSR2) != 0) signalFailed(pid, pidFile);
  std::printf(
      "eriface enroll: asked process %ld to enroll: look at the camera with a neutral face, then do as the avatar "
      "does\n",
      static_cast<long>(pid));
  return 0;
}

}  // namespace eriface
