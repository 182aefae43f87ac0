// eriface-tools' own subcommands (cli.hpp).
#include "cascade/cascade_file.hpp"
#include "cli.hpp"

namespace eriface {

void ToolCommands::addReduce(CLI::App& app) {
  reduce = app.add_subcommand(
      "reduce",
      "Keep at most a budget of support vectors per SVR group of a model, refitted to the full model's outputs");
  reduce->add_option("--model", ro.model, "the trained model (.erim)")->required();
  reduce->add_option("--data", ro.dataDirs, "a sequence folder the refit takes samples from; repeatable")->required();
  reduce->add_option("--out", ro.out, "the reduced model to write (.erim)")->required();
  reduce->add_option("--keep-data", ro.keepDirs,
                     "a sequence folder (e.g. a real person's) whose frames the model holds as support vectors: "
                     "those are always kept, and its frames join the fit; repeatable");
  reduce->add_option("--keep-weight", ro.keepWeight, "how much a --keep-data frame weighs in the fit")
      ->check(CLI::Range(0.0, 1000.0))
      ->capture_default_str();
  reduce->add_option("--detector-data", ro.detectorDirs,
                     "a sequence folder also taken as the device aligns it (face tracker, eyes, registration): "
                     "the faces the kiosk will see; repeatable");
  reduce
      ->add_option("--noise", ro.noise,
                   "each sample also enters with this much Gaussian noise on every (whitened) feature, so the "
                   "reduced model follows the full one between and beyond the training faces too")
      ->check(CLI::Range(0.0, 10.0))
      ->capture_default_str();
  reduce
      ->add_option("--budget", ro.budgets,
                   "support vectors per SVR group: one value, or one per group in the model's order (model info "
                   "lists them); 0 keeps a group whole")
      ->delimiter(',')
      ->check(CLI::Range(0, 100000))
      ->capture_default_str();
  reduce->add_option("--every", ro.every, "every N-th frame of each sequence is a sample")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  reduce->add_option("--ridge", ro.ridge, "the least squares' regularisation, relative to the mean kernel energy")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  reduce
      ->add_option("--select", ro.select,
                   "how the kept support vectors are chosen: importance (largest coefficients over the group's "
                   "FAPs), spread, or greedy (rounds of refitting and adding those that best explain the rest)")
      ->check(CLI::IsMember({"importance", "spread", "greedy"}))
      ->capture_default_str();
  reduce->add_flag("!--no-mirror", ro.mirror, "do not also take each frame mirrored");
  reduce->add_flag("!--no-keep-svs", ro.keepSvs,
                   "the --keep-data frames join the fit (weighted) but their support vectors are not forced in");
}

void ToolCommands::addTrain(CLI::App& app) {
  train = app.add_subcommand("train", "Train an ERI -> FAP model from labelled sequences");
  train->add_option("--data", to.dataDirs, "a sequence folder (video.avi, labels.fap, meta.json); repeatable")
      ->required();
  train->add_option("--out", to.out, "the model file to write (.erim)")->required();
  train->add_option("--report", to.reportDir, "write an HTML report with plots to this folder");
  train->add_option("--svr", to.svr, "epsilon or nu (the paper's two SVR types)");
  train
      ->add_option(
          "--theta", to.theta,
          "variance the eigen-ERIs keep (eq. 7): one value, or one per face region: the upper face, its flow (unless "
          "--no-upper-flow), the lower face, the mouth box, the mouth's flow")
      ->delimiter(',')
      ->check(CLI::Range(0.5, 0.9999));
  train->add_option("--max-j", to.maxJ, "at most this many eigen-ERIs")->check(CLI::Range(1, 400));
  train
      ->add_option("--svr-samples", to.svrSamples,
                   "each SVR trains on at most this many frames (spread evenly): one value, or three: the upper face's "
                   "(brows, lids), "
                   "the lower face's, the mouth flow's (lip corners') SVRs")
      ->delimiter(',')
      ->check(CLI::Range(100, 100000));
  train
      ->add_option("--grid-samples", to.gridSamples,
                   "the cross-validated grid search over C, gamma and epsilon (or nu) uses at most this many frames")
      ->check(CLI::Range(30, 100000));
  train->add_option("--faps", to.faps, "train only these FAPs (default: the engine's 21 and head pitch, yaw 48-49)")
      ->delimiter(',');
  train->add_flag("!--no-mirror", to.mirror, "do not also train on each frame mirrored (left and right FAPs swapped)");
  train
      ->add_option("--light", to.light,
                   "the ERI's light normalisation: none, or median-halves (each half of the face divided by its "
                   "median ratio, against light changes since the neutral)")
      ->check(CLI::IsMember({"none", "median-halves"}))
      ->capture_default_str();
  train
      ->add_option("--real-weight", to.realWeight,
                   "each frame of a real person (teacher labels) counts this many times in training")
      ->check(CLI::Range(1, 20))
      ->capture_default_str();
  train
      ->add_option("--whiten", to.whiten,
                   "how far the features are whitened: 1 gives each unit variance, 0 one scale per face region "
                   "(the small components then weigh as little as they vary)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  train->add_flag("!--no-linear", to.linear,
                  "no linear term: each FAP is its SVR alone (by default a linear term on the flow features "
                  "comes first and the SVR learns what it leaves)");
  train->add_option("--linear-ridge", to.linearRidge, "the linear term's ridge, over the fit's summed weight")
      ->check(CLI::Range(0.0, 1e3))
      ->capture_default_str();
  train
      ->add_option("--linear-real-share", to.linearRealShare,
                   "the share of the linear term's fit that the real people's frames weigh (0: each frame once)")
      ->check(CLI::Range(0.0, 0.95))
      ->capture_default_str();
  train->add_flag("!--no-linear-eyes", to.linearEyes,
                  "the upper lids' linear terms read the flow only (by default also the ERI's pixels over the eyes, "
                  "whose ratios a closing lid raises)");
  train->add_flag("!--linear-lids-both-eyes", to.linearLidsOwnSide,
                  "each upper lid's linear term reads both eyes (by default its own side of the face only, so that "
                  "a wink closes one eye)");
  train->add_flag("!--no-linear-mouth", to.linearMouth,
                  "the mouth's linear terms read the flow only (by default also the ERI's pixels over the mouth and "
                  "chin, whose ratios the lips, the teeth and the mouth's opening change)");
  train
      ->add_option("--linear-faps", to.linearFaps,
                   "which FAPs get a linear term: upper-and-mouth (the brows', lids' and mouth's, whose motion "
                   "the flow patches cover; not the jaw's and the other whole-face FAPs'), all, or a list such "
                   "as 12,13")
      ->capture_default_str();
  train
      ->add_option("--residual-share", to.residualShare,
                   "how much of its SVR's estimate a FAP with a linear term keeps, as FAP:SHARE,... (shares in "
                   "(0, 1]; FAPs not listed keep it all), or none")
      ->capture_default_str();
  train
      ->add_option("--align", to.align,
                   "how the training frames are aligned: detector (the device's own face tracker and "
                   "registration, so the model learns the alignment it will get) or oracle (meta.json's eye "
                   "centres)")
      ->check(CLI::IsMember({"detector", "oracle"}))
      ->capture_default_str();
  train->add_flag("--upper-flow-alone", to.upperFlowAlone,
                  "brows and lids regress on the upper face's flow alone (not also its eigen-ERIs)");
  train
      ->add_option("--lips-from", to.lipsFrom,
                   "what the mid upper lip and the stretch (4, 6, 7) regress on: mouth (the mouth box and its flow, "
                   "as the lip corners) or lower-face")
      ->check(CLI::IsMember({"mouth", "lower-face"}))
      ->capture_default_str();
  train
      ->add_option("--jaw-from", to.jawFrom,
                   "what the jaw (3) regresses on: whole-face (the lower face with every region's features, the "
                   "mouth's flow too; its other FAPs then as well), lower-face, or mouth")
      ->check(CLI::IsMember({"whole-face", "lower-face", "mouth"}))
      ->capture_default_str();
  train->add_flag("!--no-upper-flow", to.upperFlow,
                  "do not measure the upper face's flow (brows and lids then regress on its ERI alone)");

  addReduce(app);
}

void ToolCommands::add(CLI::App& app) {
  synth = app.add_subcommand("synth", "Render a synthetic person with known FAPs");
  synth->add_option("--out", so.outDir, "output folder (video.avi, labels.fap, meta.json)")->required();
  synth->add_option("--frames", so.frames, "number of frames (24 per second)")->check(CLI::Range(1, 100000));
  synth->add_option("--seed", so.seed, "identity, environment and motion seed");
  synth->add_option("--imitate", so.imitate,
                    "GAIN,DELAY: first copy the avatar through the enrollment at GAIN of its size (e.g. 0.6-1.2), "
                    "DELAY seconds late (e.g. 0.2-0.6), then perform --frames of one's own");
  synth
      ->add_option("--head-turn", so.variation.headTurn,
                   "scale of the head's rotation: 1 the default people (yaw within 6-15 degrees, pitch 4-10, roll "
                   "3-8), 2 twice that, as real people turn in stills and clips")
      ->check(CLI::Range(0.0, 3.0))
      ->capture_default_str();
  synth->add_flag("--winks", so.variation.winks,
                  "also wink every few seconds: one upper lid closes, the other stays (the default people close both "
                  "together)");

  addTrain(app);

  eval = app.add_subcommand("eval", "Per-FAP RMSE, MAE and Pearson r of a model on labelled sequences");
  eval->add_option("--model", eo.model, "model file (.erim)")->required();
  eval->add_option("--data", eo.dataDirs, "a sequence folder; repeatable")->required();
  eval->add_option("--align", eo.align,
                   "detector: find and align the face in the pixels (the product's path); oracle: the eye centres "
                   "in meta.json (synthetic data)")
      ->check(CLI::IsMember({"detector", "oracle"}))
      ->capture_default_str();
  eval->add_flag("--json", eo.json, "print JSON");
  eval->add_flag("--enroll", eo.enroll,
                 "sequences that open with an enrollment (synth --imitate): enroll on it, then score the rest with "
                 "the generic and the personal model");
  eval->add_option(
          "--enroll-features", eo.enrollFeatures,
          "with --enroll: the leading eigen-ERI features the personal model reads beside the generic estimates")
      ->check(CLI::Range(0, 400))
      ->capture_default_str();
  eval->add_option("--enroll-fit", eo.enrollFit,
                   "with --enroll: ridge (a correction on the features and estimates where cross-validation finds one, "
                   "else the rescale) or rescale (each generic estimate's gain and offset only)")
      ->check(CLI::IsMember({"ridge", "rescale"}))
      ->capture_default_str();
  eval->add_option("--enroll-dump", eo.enrollDump,
                   "with --enroll: also write the enrollment's taken frames and the scored frames after it (folder, "
                   "enroll or free, step, the personal model's integer input z0.., the labels) to this CSV");
  eval->add_option("--dump", eo.dump, "also write every scored label and estimate to this CSV (to pool runs)");
  eval->add_option("--features-out", eo.featuresOut,
                   "also write every frame's whitened features (what the SVRs see) to this CSV");
  eval->add_option("--inputs-out", eo.inputsOut,
                   "also write every scored frame's labels and the engine's raw input (the masked ERI, then the "
                   "flow features) as float32 rows to PREFIX.f32, and which frame each row is to PREFIX.tsv");

  detect = app.add_subcommand("detect", "Find faces (box, eye centres, confidence) in an image or a video");
  detect->add_option("--image", dopt.image, "an image file");
  detect->add_option("--video", dopt.video, "a video file (the tracker runs over it)");
  detect->add_option("--cascade", dopt.cascade,
                     std::string("an OpenCV LBP cascade (default ") + kDefaultFaceCascade + ")");
  detect->add_flag("--opencv", dopt.opencv, "also print what cv::CascadeClassifier finds (scale 1.1, minNeighbors 3)");
  detect->add_option("--frames", dopt.maxFrames, "video: stop after N frames");
  detect->add_flag("--json", dopt.json, "print JSON");

  label = app.add_subcommand(
      "label",
      "Label a real person's video or stills with FAPs from a landmark teacher (a dataset for train and eval)");
  label->add_option("--input", lo.input, "a video, a folder of images, or a text file listing images")->required();
  label->add_option("--teacher", lo.teacher, "the Face Mesh V2 ONNX file (face_landmarks_detector_fp32_cv46.onnx)")
      ->required();
  label->add_option("--out", lo.outDir, "output folder (video.avi, labels.fap, meta.json)")->required();
  label->add_option("--neutral", lo.neutral,
                    "the neutral frames, A-B or A (0-based; default: a video's first second, the first still)");
  label->add_option("--overlay", lo.overlayDir, "also write PNGs of the landmarks and FAPs to this folder");
  label->add_option("--overlay-every", lo.overlayEvery, "one overlay per N frames")->check(CLI::Range(1, 100000));
  label->add_option("--width", lo.width, "output frame width")->check(CLI::Range(64, 4096))->capture_default_str();
  label->add_option("--height", lo.height, "output frame height")->check(CLI::Range(64, 4096))->capture_default_str();
  label
      ->add_option("--eye-distance", lo.eyeDistance,
                   "the output is scaled so the neutral face's inter-ocular distance is this many pixels")
      ->check(CLI::Range(16.0, 1000.0))
      ->capture_default_str();
  label->add_option("--frames", lo.maxFrames, "stop after N input frames");
  label
      ->add_option("--head", lo.head,
                   "how the head's motion since the neutral is removed before the FAPs are read: 3d (the mesh's "
                   "depth: a turned head is turned back) or similarity (in the image plane only)")
      ->check(CLI::IsMember({"3d", "similarity"}))
      ->capture_default_str();
  label->add_flag("--raw", lo.raw,
                  "the displacements in FAPU as measured, without the per-FAP scale that matches them to the "
                  "synthetic truth (to measure that scale)");

  compare = app.add_subcommand(
      "compare", "Per-FAP r, RMSE and gain of a labelled folder's FAPs against a truth (e.g. the teacher on synth)");
  compare->add_option("--truth", co.truthDirs, "a folder with the true labels.fap (e.g. from synth); repeatable")
      ->required();
  compare
      ->add_option("--labels", co.labelDirs,
                   "the labelled folder of the same frames (from label; its meta.json maps them); one per --truth")
      ->required();
  compare->add_flag("--json", co.json, "print JSON");

  winks = app.add_subcommand(
      "winks", "Real winks for eval from a labelled clip: its strongest blink's half beside an open frame's half");
  winks->add_option("--data", wo.data, "a folder label wrote from a clip with a blink")->required();
  winks->add_option("--out", wo.out, "the dataset folder to write (video.avi, labels.fap, meta.json)")->required();

  bench = app.add_subcommand("bench", "Per-frame cost of the ERI engine, fixed point against float references");
  bench->add_option("--model", bo.model, "model file (.erim)");
  bench->add_option("--reps", bo.reps, "repetitions (the median is reported)")->check(CLI::Range(1, 1000));
  bench->add_flag("--json", bo.json, "print JSON");
  bench->add_option("--teachers", bo.teachers,
                    "the folder holding teacher-mesh/ and teacher/ (the landmark CNNs timed beside the vision stage; "
                    "default $ERIFACE_SHARED/models, else ../shared/models; left out when absent)");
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
  else if (*label)
    rc = runLabel(lo);
  else if (*compare)
    rc = runCompare(co);
  else if (*reduce)
    rc = runReduce(ro);
  else if (*winks)
    rc = runWinks(wo);
  else
    return false;
  return true;
}

}  // namespace eriface
