// eriface: the program. Command line, subcommand dispatch and exit codes
// (0 ok, 1 runtime failure, 2 usage or bad input).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>

#include "cli_error.hpp"
#include "commands.hpp"
#include "cascade/cascade_file.hpp"
#include "eri/model.hpp"
#include "fap/fap_file.hpp"
#include "render/egl_headless.hpp"

int main(int argc, char** argv) {
  using namespace eriface;
  CLI::App app{"eriface: a camera-driven MPEG-4 facial expression avatar for kiosks"};
  app.require_subcommand(1);

  RenderOptions ro;
  auto* render = app.add_subcommand("render", "Render the avatar performing a .fap file");
  render->add_option("--fap", ro.fapPath, "MPEG-4 FAP text file")->required();
  render->add_option("--out", ro.out, "output .avi (MJPG) or a folder for PNG frames")->required();
  render->add_option("--width", ro.width, "frame width")->check(CLI::Range(16, 4096));
  render->add_option("--height", ro.height, "frame height")->check(CLI::Range(16, 4096));
  render->add_option("--frames", ro.maxFrames, "render at most N frames")->check(CLI::NonNegativeNumber);

  SynthOptions so;
  auto* synth = app.add_subcommand("synth", "Render a synthetic person with known FAPs");
  synth->add_option("--out", so.outDir, "output folder (video.avi, labels.fap, meta.json)")->required();
  synth->add_option("--frames", so.frames, "number of frames (24 per second)")->check(CLI::Range(1, 100000));
  synth->add_option("--seed", so.seed, "identity, environment and motion seed");

  RunOptions rn;
  auto* run = app.add_subcommand("run", "Run the pipeline: camera -> face -> FAPs -> avatar -> display");
  run->add_option("--config", rn.config, "TOML config (default /etc/eriface/eriface.toml when it exists)");
  run->add_option("--source", rn.source, "v4l2:/dev/videoN, libcamera[:ID], file:PATH or synth:seed=N (default synth:seed=1)");
  run->add_option("--display", rn.display, "kms[:/dev/dri/cardN], headless or none (default headless)");
  run->add_flag("--overlay", rn.overlay, "start with the debug overlay on (camera, face box, ERI, FAP bars)");
  run->add_option("--record", rn.record, "record the avatar to this .avi");
  run->add_option("--fap-out", rn.fapOut, "write the FAPs driving the avatar to this .fap (or .csv: with capture times)");
  run->add_option("--stats-json", rn.statsJson, "write statistics to this JSON file at exit");
  run->add_option("--model", rn.model, "ERI -> FAP model (.erim; default models/default.erim)");
  run->add_option("--state-dir", rn.stateDir, "where the calibration lives (default /var/lib/eriface)");
  run->add_option("--pid-file", rn.pidFile, "write the process id here (for eriface calibrate)");
  run->add_flag("--calibrate-from-start", rn.calibrateFromStart,
                "take the first second of the source as the neutral face (recorded clips, tests)");
  run->add_flag("--free-run", rn.freeRun, "file: sources: as fast as possible instead of the file's frame rate");
  run->add_option("--frames", rn.frames, "stop after N frames (0 = until the source ends or a signal)")
      ->check(CLI::NonNegativeNumber);

  std::string calPid = kDefaultPidFile;
  auto* calibrate = app.add_subcommand("calibrate", "Ask the running eriface to calibrate the neutral face now");
  calibrate->add_option("--pid-file", calPid, "the running instance's pid file")->capture_default_str();

  TrainOptions to;
  auto* train = app.add_subcommand("train", "Train an ERI -> FAP model from labelled sequences");
  train->add_option("--data", to.dataDirs, "a sequence folder (video.avi, labels.fap, meta.json); repeatable")->required();
  train->add_option("--out", to.out, "the model file to write (.erim)")->required();
  train->add_option("--report", to.reportDir, "write an HTML report with plots to this folder");
  train->add_option("--svr", to.svr, "epsilon or nu (the paper's two SVR types)");
  train->add_option("--theta", to.theta,
                    "variance the eigen-ERIs keep (eq. 7): one value, or four: the upper face, the lower face, the mouth box, "
                    "the mouth's flow")
      ->delimiter(',')
      ->check(CLI::Range(0.5, 0.9999));
  train->add_option("--max-j", to.maxJ, "at most this many eigen-ERIs")->check(CLI::Range(1, 400));
  train->add_option("--svr-samples", to.svrSamples,
                    "each SVR trains on at most this many frames (spread evenly): one value, or three: the upper face's, "
                    "the lower face's, the mouth flow's (lip corners') SVRs")
      ->delimiter(',')
      ->check(CLI::Range(100, 100000));
  train->add_option("--grid-samples", to.gridSamples,
                    "the cross-validated grid search over C, gamma and epsilon (or nu) uses at most this many frames")
      ->check(CLI::Range(30, 100000));
  train->add_option("--faps", to.faps, "train only these FAPs (default: the engine's 21 and head pitch, yaw 48-49)")
      ->delimiter(',');
  train->add_flag("!--no-mirror", to.mirror, "do not also train on each frame mirrored (left and right FAPs swapped)");

  EvalOptions eo;
  auto* eval = app.add_subcommand("eval", "Per-FAP RMSE, MAE and Pearson r of a model on labelled sequences");
  eval->add_option("--model", eo.model, "model file (.erim)")->required();
  eval->add_option("--data", eo.dataDirs, "a sequence folder; repeatable")->required();
  eval->add_option("--align", eo.align,
                   "detector: find and align the face in the pixels (the product's path); oracle: the eye centres "
                   "in meta.json (synthetic data)")
      ->check(CLI::IsMember({"detector", "oracle"}))
      ->capture_default_str();
  eval->add_flag("--json", eo.json, "print JSON");

  std::string modelPath;
  auto* model = app.add_subcommand("model", "Inspect a model");
  auto* info = model->add_subcommand("info", "Print what a model holds");
  info->add_option("model", modelPath, "model file (.erim)")->required();
  model->require_subcommand(1);

  DetectOptions dopt;
  auto* detect = app.add_subcommand("detect", "Find faces (box, eye centres, confidence) in an image or a video");
  detect->add_option("--image", dopt.image, "an image file");
  detect->add_option("--video", dopt.video, "a video file (the tracker runs over it)");
  detect->add_option("--cascade", dopt.cascade,
                     std::string("an OpenCV LBP cascade (default ") + kDefaultFaceCascade + ")");
  detect->add_flag("--opencv", dopt.opencv, "also print what cv::CascadeClassifier finds (scale 1.1, minNeighbors 3)");
  detect->add_option("--frames", dopt.maxFrames, "video: stop after N frames");
  detect->add_flag("--json", dopt.json, "print JSON");

  BenchOptions bo;
  auto* bench = app.add_subcommand("bench", "Per-frame cost of the ERI engine, fixed point against float references");
  bench->add_option("--model", bo.model, "model file (.erim)");
  bench->add_option("--reps", bo.reps, "repetitions (the median is reported)")->check(CLI::Range(1, 1000));
  bench->add_flag("--json", bo.json, "print JSON");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  try {
    if (*render) return runRender(ro);
    if (*synth) return runSynth(so);
    if (*run) return runRun(rn);
    if (*calibrate) return runCalibrate(calPid);
    if (*train) return runTrain(to);
    if (*eval) return runEval(eo);
    if (*info) return runModelInfo(modelPath);
    if (*bench) return runBench(bo);
    if (*detect) return runDetect(dopt);
  } catch (const FapFormatError& e) {
    std::fprintf(stderr, "eriface: %s\n", e.what());
    return 2;
  } catch (const ModelError& e) {
    std::fprintf(stderr, "eriface: %s\n", e.what());
    return 2;
  } catch (const UsageError& e) {
    std::fprintf(stderr, "eriface: %s\n", e.what());
    return 2;
  } catch (const RenderError& e) {
    std::fprintf(stderr, "eriface: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "eriface: %s\n", e.what());
    return 1;
  }
  return 2;
}
