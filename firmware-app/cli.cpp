#include "cli.hpp"

#include "cascade/cascade_file.hpp"
#include "cli_error.hpp"
#include "eri/model.hpp"
#include "fap/fap_file.hpp"
#include "render/egl_headless.hpp"

namespace eriface {

void KioskCommands::add(CLI::App& app) {
  KioskCommands& k = *this;
  k.render = app.add_subcommand("render", "Render the avatar performing a .fap file");
  k.render->add_option("--fap", k.ro.fapPath, "MPEG-4 FAP text file")->required();
  k.render->add_option("--out", k.ro.out, "output .avi (MJPG) or a folder for PNG frames")->required();
  k.render->add_option("--width", k.ro.width, "frame width")->check(CLI::Range(16, 4096));
  k.render->add_option("--height", k.ro.height, "frame height")->check(CLI::Range(16, 4096));
  k.render->add_option("--frames", k.ro.maxFrames, "render at most N frames")->check(CLI::NonNegativeNumber);

  k.run = app.add_subcommand("run", "Run the pipeline: camera -> face -> FAPs -> avatar -> display");
  k.run->add_option("--config", k.rn.config, "TOML config (default /etc/eriface/eriface.toml when it exists)");
  k.run->add_option(
      "--source", k.rn.source,
      "v4l2:/dev/videoN, libcamera[:ID], file:PATH, or synth:seed=N with eriface-tools (default synth:seed=1)");
  k.run->add_option("--display", k.rn.display, "kms[:/dev/dri/cardN], headless or none (default headless)");
  k.run->add_flag("--overlay", k.rn.overlay, "start with the debug overlay on (camera, face box, ERI, FAP bars)");
  k.run->add_option("--record", k.rn.record, "record the avatar to this .avi");
  k.run->add_option("--fap-out", k.rn.fapOut,
                    "write the FAPs driving the avatar to this .fap (or .csv: with capture times)");
  k.run->add_option("--stats-json", k.rn.statsJson, "write statistics to this JSON file at exit");
  k.run->add_option("--model", k.rn.model, "ERI -> FAP model (.erim; default models/default.erim)");
  k.run->add_option("--state-dir", k.rn.stateDir, "where the calibration lives (default /var/lib/eriface)");
  k.run->add_option("--pid-file", k.rn.pidFile, "write the process id here (for eriface calibrate)");
  k.run->add_flag("--calibrate-from-start", k.rn.calibrateFromStart,
                  "take the first second of the source as the neutral face (recorded clips, tests)");
  k.run->add_flag("--free-run", k.rn.freeRun, "file: sources: as fast as possible instead of the file's frame rate");
  k.run->add_option("--frames", k.rn.frames, "stop after N frames (0 = until the source ends or a signal)")
      ->check(CLI::NonNegativeNumber);

  k.calibrate = app.add_subcommand("calibrate", "Ask the running eriface to calibrate the neutral face now");
  k.calibrate->add_option("--pid-file", k.calPid, "the running instance's pid file")->capture_default_str();

  auto* model = app.add_subcommand("model", "Inspect a model");
  k.info = model->add_subcommand("info", "Print what a model holds");
  k.info->add_option("model", k.modelPath, "model file (.erim)")->required();
  model->require_subcommand(1);
}

bool KioskCommands::dispatch(int& rc, SynthOpener synth) const {
  if (*render)
    rc = runRender(ro);
  else if (*run)
    rc = runRun(rn, synth);
  else if (*calibrate)
    rc = runCalibrate(calPid);
  else if (*info)
    rc = runModelInfo(modelPath);
  else
    return false;
  return true;
}

int exitCodeOf(const std::exception& e) {
  if (dynamic_cast<const FapFormatError*>(&e) || dynamic_cast<const ModelError*>(&e) ||
      dynamic_cast<const UsageError*>(&e))
    return 2;
  return 1;  // runtime failures, RenderError among them
}

}  // namespace eriface
