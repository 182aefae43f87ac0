// eriface-tools' own subcommands (cli.hpp).
#include "cascade/cascade_file.hpp"
#include "cli.hpp"

namespace eriface {

void ToolCommands::add(CLI::App& app) {
  ToolCommands& t = *this;
  t.synth = app.add_subcommand("synth", "Render a synthetic person with known FAPs");
  t.synth->add_option("--out", t.so.outDir, "output folder (video.avi, labels.fap, meta.json)")->required();
  t.synth->add_option("--frames", t.so.frames, "number of frames (24 per second)")->check(CLI::Range(1, 100000));
  t.synth->add_option("--seed", t.so.seed, "identity, environment and motion seed");

  t.train = app.add_subcommand("train", "Train an ERI -> FAP model from labelled sequences");
  t.train->add_option("--data", t.to.dataDirs, "a sequence folder (video.avi, labels.fap, meta.json); repeatable")
      ->required();
  t.train->add_option("--out", t.to.out, "the model file to write (.erim)")->required();
  t.train->add_option("--report", t.to.reportDir, "write an HTML report with plots to this folder");
  t.train->add_option("--svr", t.to.svr, "epsilon or nu (the paper's two SVR types)");
  t.train
      ->add_option(
          "--theta", t.to.theta,
          "variance the eigen-ERIs keep (eq. 7): one value, or four: the upper face, the lower face, the mouth box, "
          "the mouth's flow")
      ->delimiter(',')
      ->check(CLI::Range(0.5, 0.9999));
  t.train->add_option("--max-j", t.to.maxJ, "at most this many eigen-ERIs")->check(CLI::Range(1, 400));
  t.train
      ->add_option(
          "--svr-samples", t.to.svrSamples,
          "each SVR trains on at most this many frames (spread evenly): one value, or three: the upper face's, "
          "the lower face's, the mouth flow's (lip corners') SVRs")
      ->delimiter(',')
      ->check(CLI::Range(100, 100000));
  t.train
      ->add_option("--grid-samples", t.to.gridSamples,
                   "the cross-validated grid search over C, gamma and epsilon (or nu) uses at most this many frames")
      ->check(CLI::Range(30, 100000));
  t.train->add_option("--faps", t.to.faps, "train only these FAPs (default: the engine's 21 and head pitch, yaw 48-49)")
      ->delimiter(',');
  t.train->add_flag("!--no-mirror", t.to.mirror,
                    "do not also train on each frame mirrored (left and right FAPs swapped)");

  t.eval = app.add_subcommand("eval", "Per-FAP RMSE, MAE and Pearson r of a model on labelled sequences");
  t.eval->add_option("--model", t.eo.model, "model file (.erim)")->required();
  t.eval->add_option("--data", t.eo.dataDirs, "a sequence folder; repeatable")->required();
  t.eval
      ->add_option("--align", t.eo.align,
                   "detector: find and align the face in the pixels (the product's path); oracle: the eye centres "
                   "in meta.json (synthetic data)")
      ->check(CLI::IsMember({"detector", "oracle"}))
      ->capture_default_str();
  t.eval->add_flag("--json", t.eo.json, "print JSON");

  t.detect = app.add_subcommand("detect", "Find faces (box, eye centres, confidence) in an image or a video");
  t.detect->add_option("--image", t.dopt.image, "an image file");
  t.detect->add_option("--video", t.dopt.video, "a video file (the tracker runs over it)");
  t.detect->add_option("--cascade", t.dopt.cascade,
                       std::string("an OpenCV LBP cascade (default ") + kDefaultFaceCascade + ")");
  t.detect->add_flag("--opencv", t.dopt.opencv,
                     "also print what cv::CascadeClassifier finds (scale 1.1, minNeighbors 3)");
  t.detect->add_option("--frames", t.dopt.maxFrames, "video: stop after N frames");
  t.detect->add_flag("--json", t.dopt.json, "print JSON");

  t.bench = app.add_subcommand("bench", "Per-frame cost of the ERI engine, fixed point against float references");
  t.bench->add_option("--model", t.bo.model, "model file (.erim)");
  t.bench->add_option("--reps", t.bo.reps, "repetitions (the median is reported)")->check(CLI::Range(1, 1000));
  t.bench->add_flag("--json", t.bo.json, "print JSON");
}

bool ToolCommands::dispatch(int& rc) const {
  if (*synth)
    rc = runSynth(so);
  else if (*train)
    rc = runTrain(to);
  else if (*eval)
    rc = runEval(eo);
  else if (*bench)
    rc = runBench(bo);
  else if (*detect)
    rc = runDetect(dopt);
  else
    return false;
  return true;
}

}  // namespace eriface
