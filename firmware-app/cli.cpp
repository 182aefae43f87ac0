#include "cli.hpp"

#include "avatar/gltf_avatar.hpp"
#include "cascade/cascade_file.hpp"
#include "cli_error.hpp"
#include "eri/model.hpp"
#include "fap/fap_file.hpp"
#include "render/egl_headless.hpp"

namespace eriface {

namespace {
const std::vector<std::string> kDrives{"auto", "arkit", "valid", "points"};
constexpr const char* kDriveHelp =
    "how FAPs drive a glTF avatar: auto, arkit, valid (its morph targets) or points (the feature points beside it)";
}  // namespace

void KioskCommands::add(CLI::App& app) {
  const auto nonEmpty = CLI::Validator(
      [](const std::string& s) { return s.empty() ? std::string("must not be empty") : std::string(); }, "PATH");
  render = app.add_subcommand("render", "Render the avatar performing a .fap file");
  render->add_option("--fap", ro.fapPath, "MPEG-4 FAP text file")->required();
  render->add_option("--out", ro.out, "output .avi (MJPG) or a folder for PNG frames")->required();
  render->add_option("--width", ro.width, "frame width")->check(CLI::Range(16, 4096));
  render->add_option("--height", ro.height, "frame height")->check(CLI::Range(16, 4096));
  render->add_option("--frames", ro.maxFrames, "render at most N frames")->check(CLI::NonNegativeNumber);
  render->add_option("--avatar", ro.avatar, "a glTF 2.0 avatar (.glb / .gltf) instead of the built-in head")
      ->check(nonEmpty);
  render->add_option("--morphs", ro.morphs, kDriveHelp)->check(CLI::IsMember(kDrives))->capture_default_str();

  // A path option given as "" is a mistake, not a request for the default.
  run = app.add_subcommand("run", "Run the pipeline: camera -> face -> FAPs -> avatar -> display");
  run->add_option("--config", rn.config, "TOML config (default /etc/eriface/eriface.toml when it exists)")
      ->check(nonEmpty);
  run->add_option(
      "--source", rn.source,
      "v4l2:/dev/videoN, libcamera[:ID], file:PATH, or synth:seed=N with eriface-tools (default synth:seed=1)");
  run->add_option("--display", rn.display, "kms[:/dev/dri/cardN], headless or none (default headless)");
  run->add_flag("--overlay", rn.overlay, "start with the debug overlay on (camera, face box, ERI, FAP bars)");
  run->add_option("--record", rn.record, "record the avatar to this .avi")->check(nonEmpty);
  run->add_option("--avatar", rn.avatar, "a glTF 2.0 avatar (.glb / .gltf) instead of the built-in head")
      ->check(nonEmpty);
  run->add_option("--fap-out", rn.fapOut,
                  "write the FAPs driving the avatar to this .fap (or .csv: with capture times)")
      ->check(nonEmpty);
  run->add_option("--stats-json", rn.statsJson, "write statistics to this JSON file at exit")->check(nonEmpty);
  run->add_option("--model", rn.model, "ERI -> FAP model (.erim; default models/default.erim)")->check(nonEmpty);
  run->add_option("--state-dir", rn.stateDir, "where the calibration lives (default /var/lib/eriface)")
      ->check(nonEmpty);
  run->add_option("--pid-file", rn.pidFile, "write the process id here (for eriface calibrate)")->check(nonEmpty);
  run->add_flag("--calibrate-from-start", rn.calibrateFromStart,
                "take the first second of the source as the neutral face (recorded clips, tests)");
  run->add_flag("--enroll-from-start", rn.enrollFromStart,
                "start an enrollment at once: a neutral calibration, then the avatar's expressions to copy (tests)");
  run->add_flag("--free-run", rn.freeRun, "file: sources: as fast as possible instead of the file's frame rate");
  run->add_option("--frames", rn.frames, "stop after N frames (0 = until the source ends or a signal)")
      ->check(CLI::NonNegativeNumber);

  calibrate = app.add_subcommand("calibrate", "Ask the running eriface to calibrate the neutral face now");
  calibrate->add_option("--pid-file", calPid, "the running instance's pid file")->capture_default_str();

  enroll = app.add_subcommand(
      "enroll", "Ask the running eriface to enroll the visitor: copy the avatar's expressions for half a minute");
  enroll->add_option("--pid-file", enrollPid, "the running instance's pid file")->capture_default_str();
  enroll->add_flag("--forget", forget, "forget the personal model instead: back to the generic model");

  auto* model = app.add_subcommand("model", "Inspect a model");
  info = model->add_subcommand("info", "Print what a model holds");
  info->add_option("model", modelPath, "model file (.erim)")->required();
  model->require_subcommand(1);

  auto* avatar = app.add_subcommand("avatar", "glTF avatars: what eriface drives in one, or the built-in head as one");
  avatarInfo = avatar->add_subcommand("info", "Print a glTF avatar's meshes, morphs and how the FAPs drive them");
  avatarInfo->add_option("file", avatarPath, "glTF 2.0 file (.glb / .gltf)")->required();
  avatarInfo->add_option("--morphs", avatarMorphs, kDriveHelp)->check(CLI::IsMember(kDrives))->capture_default_str();
  avatarExport = avatar->add_subcommand(
      "export", "Write the built-in head as glTF 2.0, its expressions as ARKit-named morph targets");
  avatarExport->add_option("--out", avatarOut, "the .glb to write")->required()->check(nonEmpty);
  avatar->require_subcommand(1);
}

bool KioskCommands::dispatch(int& rc, SynthOpener synth) const {
  if (*render)
    rc = runRender(ro);
  else if (*run)
    rc = runRun(rn, synth);
  else if (*calibrate)
    rc = runCalibrate(calPid);
  else if (*enroll)
    rc = runEnroll(enrollPid, forget);
  else if (*info)
    rc = runModelInfo(modelPath);
  else if (*avatarInfo)
    rc = runAvatarInfo(avatarPath, avatarMorphs);
  else if (*avatarExport)
    rc = runAvatarExport(avatarOut);
  else
    return false;
  return true;
}

int exitCodeOf(const std::exception& e) {
  if (dynamic_cast<const FapFormatError*>(&e) || dynamic_cast<const ModelError*>(&e) ||
      dynamic_cast<const UsageError*>(&e) || dynamic_cast<const AvatarFileError*>(&e))
    return 2;
  return 1;  // runtime failures, RenderError among them
}

}  // namespace eriface
