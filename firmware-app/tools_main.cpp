// eriface-tools: the developer's program. The kiosk's subcommands (run, calibrate, render,
// model info), and synth, train, eval, bench and detect; `run` also takes the synthetic
// camera (synth:seed=N) as its source.
#include "cli.hpp"
#include "synth/synth_source.hpp"

namespace {

std::unique_ptr<eriface::FrameSource> openSynth(uint32_t seed, int frames) {
  return std::make_unique<eriface::SynthSource>(seed, frames);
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
