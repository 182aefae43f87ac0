// `eriface run`'s side of enrollment (issue 21), on the supervisor: the requests (SIGUSR2,
// `eriface enroll`, the button's double press), the personal model loaded at start, the fit
// on a background thread of low priority when an enrollment is done, its durable save
// beside the calibration, the swap into the vision stage, forgetting it, and the journal's
// lines for each step. The frame threads only run the recorder and the applier.
#pragma once

#include <atomic>
#include <string>
#include <thread>

#include "enroll/personal_fit.hpp"
#include "eri/personal.hpp"
#include "run_pipeline.hpp"

namespace eriface {

class PersonalKeeper {
 public:
  PersonalKeeper(RunContext& c, std::string path);
  PersonalKeeper(const PersonalKeeper&) = delete;
  PersonalKeeper& operator=(const PersonalKeeper&) = delete;
  ~PersonalKeeper();  // waits for a fit under way

  // At start-up (before the threads): the saved personal model, if any and if it fits the
  // model; what the start-up line says about it.
  static std::string loadAtStart(const Config& cfg, const std::string& path, VisionStage& stage);

  void requestEnrollment(const char* by);
  // Removes the saved model and returns the stage to the generic one.
  void forget(const char* by);
  // Removes the saved model only (a calibration's own request clears the stage).
  void forgetFile(const char* by);
  // Every supervisor tick: an enrollment that ended (journal, fit), a fit that finished
  // (saved and swapped in here, on the supervisor, if its visitor is still the one there).
  void poll();

 private:
  void fit();
  void finishFit();

  RunContext& c_;
  std::string path_;
  std::thread fitThread_;
  std::atomic<bool> fitDone_{false};
  // Bumped (on the supervisor) by every calibration, enrollment or forget request: a fit
  // started under another generation belongs to a visitor who has gone, and is dropped.
  // The supervisor both bumps it and publishes, so no request can fall between the check
  // and the swap.
  uint64_t generation_ = 0;
  uint64_t fitGeneration_ = 0;
  // The fit thread's result, read by the supervisor after fitDone_.
  PersonalModel fitted_;
  PersonalFitReport report_;
  std::string fitError_;
};

}  // namespace eriface
