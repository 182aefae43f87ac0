// eriface: the kiosk's program (run, calibrate, render, model info). Training, evaluation,
// benchmarks, detection and the synthetic camera are eriface-tools' (tools_main.cpp).
#include <cstdio>
#include <cstring>

#include "cli.hpp"

int main(int argc, char** argv) {
  using namespace eriface;
  if (argc > 1)
    for (const char* tool : {"synth", "train", "eval", "bench", "detect"})
      if (std::strcmp(argv[1], tool) == 0) {
        std::fprintf(stderr,
                     "eriface: %s is a subcommand of eriface-tools (the eriface-tools package): eriface-tools %s ...\n",
                     tool, tool);
        return 2;
      }
  CLI::App app{"eriface: a camera-driven MPEG-4 facial expression avatar for kiosks"};
  app.require_subcommand(1);
  KioskCommands kiosk;
  kiosk.add(app);
  return runProgram(app, argc, argv, [&](int& rc) { kiosk.dispatch(rc, nullptr); });
}
