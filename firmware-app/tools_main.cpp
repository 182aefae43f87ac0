// eriface-tools: the developer's program. The kiosk's subcommands (run, calibrate, render,
// model info), and synth, train, eval, bench and detect; `run` also takes the synthetic
// camera (synth:seed=N) as its source.
#include <algorithm>
#include <cmath>

#include "cli.hpp"
#include "synth/synth_script.hpp"
#include "synth/synth_source.hpp"

namespace {

std::unique_ptr<eriface::FrameSource> openSynth(const eriface::SynthSpec& s) {
  if (!s.imitate) return std::make_unique<eriface::SynthSource>(s.seed, s.frames);
  // The visitor copies the default enrollment, then performs for the frames left over.
  const eriface::EnrollmentPlan plan = eriface::makeEnrollmentPlan();
  const int enroll = eriface::kImitationLeadFrames + static_cast<int>(std::ceil(plan.durationS() * 24));
  return std::make_unique<eriface::SynthSource>(
      s.seed, eriface::imitationPerformance(s.seed, plan, {s.gain, s.delayS}, std::max(0, s.frames - enroll), 24.0));
}

}  // namespace

int main(int argc, char** argv) {
  using namespace eriface;
  CLI::App app{"eriface-tools: training, evaluation, benchmarks, detection and the synthetic camera of eriface"};
  app.require_subcommand(1);
  KioskCommands kiosk;
  ToolCommands tools;
  kiosk.add(app);
  tools.add(app);
  return runProgram(app, argc, argv, [&](int& rc) {
    if (!kiosk.dispatch(rc, openSynth)) tools.dispatch(rc);
  });
}
