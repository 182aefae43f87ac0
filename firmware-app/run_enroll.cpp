#include "run_enroll.hpp"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>

#include "storage/storage.hpp"
#include "util/alloc_count.hpp"
#include "util/read_file.hpp"

namespace eriface {

PersonalKeeper::PersonalKeeper(RunContext& c, std::string path) : c_(c), path_(std::move(path)) {}

PersonalKeeper::~PersonalKeeper() {
  if (fitThread_.joinable()) fitThread_.join();
}

std::string PersonalKeeper::loadAtStart(const Config& cfg, const std::string& path, VisionStage& stage) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return "no personal model";
  if (!cfg.enrollmentEnabled) {
    std::filesystem::remove(path, ec);
    return "personal model " + path + " removed ([enrollment] enabled = false)";
  }
  try {
    const PersonalModel p = decodePersonal(readFileCapped(path, kMaxPersonalBytes, "personal model"), path);
    stage.personal().publish(stage.engineModel(), p);
    return "personal model loaded from " + path + " (" + std::to_string(p.outputs.size()) + " FAPs, " +
           std::to_string(p.expressions) + " expressions)";
  } catch (const std::exception& e) {
    // Reported; the generic model is used and the file is kept for whoever looks into it.
    return std::string("personal model not used: ") + e.what() + "; the generic model is used (eriface enroll again)";
  }
}

void PersonalKeeper::requestEnrollment(const char* by) {
  if (!c_.cfg.enrollmentEnabled) {
    c_.service.log(5, std::string("enrollment requested (") + by + ") but [enrollment] enabled = false: not started");
    return;
  }
  if (c_.shared.fitBusy.load(std::memory_order_acquire)) {
    c_.service.log(5, std::string("enrollment requested (") + by + ") while the last one is being fitted: not started");
    return;
  }
  forgetFile(by);
  c_.service.log(6, std::string("enrollment requested (") + by +
                        "): a neutral calibration, then do as the avatar does (" +
                        std::to_string(c_.stage.enrollmentPlan().steps.size()) + " expressions, " +
                        std::to_string(static_cast<int>(c_.stage.enrollmentPlan().durationS())) + " s)");
  if (!c_.commands.tryPush(Command::Enroll)) c_.service.log(4, "enrollment request dropped: the queue is full");
}

void PersonalKeeper::forgetFile(const char* by) {
  ++generation_;  // whatever is being fitted now is for someone else
  std::error_code ec;
  if (std::filesystem::remove(path_, ec))
    c_.service.log(5, std::string("personal model ") + path_ + " removed (" + by + ")");
  else if (ec)
    c_.service.log(3, std::string("personal model ") + path_ + " could not be removed: " + ec.message());
}

void PersonalKeeper::forget(const char* by) {
  forgetFile(by);
  if (!c_.commands.tryPush(Command::Forget)) c_.service.log(4, "forget request dropped: the queue is full");
  c_.service.log(5, std::string("the generic model is used (") + by + ")");
}

void PersonalKeeper::poll() {
  if (fitDone_.load(std::memory_order_acquire)) {
    fitThread_.join();
    fitDone_.store(false, std::memory_order_relaxed);
    finishFit();
    c_.shared.fitBusy.store(false, std::memory_order_release);
  }
  const auto end = static_cast<EnrollmentEnd>(
      c_.shared.enrollEnded.exchange(static_cast<int>(EnrollmentEnd::Running), std::memory_order_acquire));
  if (end == EnrollmentEnd::Running) return;
  const EnrollmentRecorder& rec = c_.stage.recorder();
  std::string taken;
  for (size_t s = 0; s < rec.plan().steps.size(); ++s)
    if (rec.stepTaken(static_cast<int>(s))) taken += (taken.empty() ? "" : ", ") + rec.plan().steps[s].name;
  if (end != EnrollmentEnd::Done) {
    c_.shared.enrollmentsFailed.fetch_add(1, std::memory_order_relaxed);
    c_.shared.fitBusy.store(false, std::memory_order_release);
    c_.service.log(4, std::string("enrollment ended: ") + enrollmentEndName(end) + " (" +
                          std::to_string(rec.stepsTaken()) + " expressions taken" +
                          (taken.empty() ? "" : ": " + taken) + "); the generic model stays");
    return;
  }
  c_.service.log(6, "enrollment done: " + std::to_string(rec.stepsTaken()) + " expressions accepted (" + taken + "), " +
                        std::to_string(rec.frames()) + " frames; fitting");
  fitGeneration_ = generation_;
  fitThread_ = std::thread([this] { fit(); });
}

void PersonalKeeper::fit() {
  // Below the frame threads: the fit waits for them, never they for it.
  setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 19);
  const uint64_t allocations = threadHeapAllocations();
  try {
    fitted_ = fitPersonal(c_.stage.personalLayout(), c_.stage.recorder(), {}, &report_);
    fitError_.clear();
  } catch (const std::exception& e) {
    fitError_ = e.what();
  }
  // Test-only ([testing] fit_delay_ms): a slow fit, so that a test can calibrate meanwhile.
  if (c_.cfg.fitDelayMs > 0) std::this_thread::sleep_for(std::chrono::milliseconds(c_.cfg.fitDelayMs));
  if (c_.shared.warm.load(std::memory_order_acquire))
    c_.shared.fitAllocations.fetch_add(threadHeapAllocations() - allocations, std::memory_order_relaxed);
  fitDone_.store(true, std::memory_order_release);
}

void PersonalKeeper::finishFit() {
  if (!fitError_.empty()) {
    c_.shared.enrollmentsFailed.fetch_add(1, std::memory_order_relaxed);
    c_.service.log(3, "personal model not fitted: " + fitError_ + "; the generic model stays");
    return;
  }
  char line[200];
  std::snprintf(line, sizeof line,
                "personal model fitted in %.0f ms: %zu FAPs, cross-validated RMSE %.1f FAPU (the generic model "
                "rescaled: %.1f, as it is: %.1f)",
                report_.seconds * 1e3, fitted_.outputs.size(), report_.cvRmse, report_.rescaleCvRmse,
                report_.genericCvRmse);
  c_.service.log(6, line);
  if (fitGeneration_ != generation_) {
    c_.shared.enrollmentsFailed.fetch_add(1, std::memory_order_relaxed);
    c_.service.log(5,
                   "personal model not used: a calibration or a request came while it was being fitted (another "
                   "visitor); the generic model stays");
    return;
  }
  try {
    writeFileAtomically(path_, encodePersonal(fitted_), 0640);
  } catch (const StorageError& e) {
    c_.service.log(3, std::string("personal model not saved (it is used until the service stops): ") + e.what());
  }
  c_.stage.personal().publish(c_.stage.engineModel(), fitted_);
  c_.shared.enrollmentsDone.fetch_add(1, std::memory_order_relaxed);
  c_.service.log(5, "personal model in use (swapped between two frames), saved to " + path_);
}

}  // namespace eriface
