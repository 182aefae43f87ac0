// The command lines of the two programs: `eriface`, the kiosk's (run, calibrate, enroll, render,
// model info), and `eriface-tools`, the developer's (the same, plus synth, train, eval,
// bench, detect, and the synthetic camera as a run source). Each subcommand and its options
// are defined once, here.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "commands.hpp"

namespace eriface {

struct KioskCommands {
  RenderOptions ro;
  RunOptions rn;
  std::string calPid = kDefaultPidFile;
  std::string enrollPid = kDefaultPidFile;
  bool forget = false;
  std::string modelPath;
  std::string avatarPath, avatarOut, avatarMorphs = "auto";
  CLI::App *render = nullptr, *run = nullptr, *calibrate = nullptr, *enroll = nullptr, *info = nullptr;
  CLI::App *avatarInfo = nullptr, *avatarExport = nullptr;
  void add(CLI::App& app);
  // Runs the chosen subcommand; false when it is none of these. `synth`: the synthetic
  // camera for run (eriface-tools), null in the kiosk program.
  bool dispatch(int& rc, SynthOpener synth) const;
};

struct ToolCommands {
  SynthOptions so;
  TrainOptions to;
  EvalOptions eo;
  DetectOptions dopt;
  BenchOptions bo;
  LabelOptions lo;
  CompareOptions co;
  ReduceOptions ro;
  WinksOptions wo;
  CLI::App *label = nullptr, *compare = nullptr, *reduce = nullptr, *winks = nullptr;
  CLI::App *synth = nullptr, *train = nullptr, *eval = nullptr, *detect = nullptr, *bench = nullptr;
  void add(CLI::App& app);
  bool dispatch(int& rc) const;

 private:
  void addReduce(CLI::App& app);
  void addTrain(CLI::App& app);
};

// Parses and runs, mapping errors to exit codes: 0 ok, 1 runtime failure, 2 usage or bad input.
template <class Dispatch>
int runProgram(CLI::App& app, int argc, char** argv, Dispatch&& dispatch);
int exitCodeOf(const std::exception& e);

template <class Dispatch>
int runProgram(CLI::App& app, int argc, char** argv, Dispatch&& dispatch) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  try {
    int rc = 2;
    dispatch(rc);
    return rc;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "eriface: %s\n", e.what());
    return exitCodeOf(e);
  }
}

}  // namespace eriface
