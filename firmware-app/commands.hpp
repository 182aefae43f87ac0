// The eriface subcommands.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "synth/synth_script.hpp"

namespace eriface {

class FrameSource;

struct RenderOptions {
  std::string fapPath;
  std::string out;  // .avi, or a folder for PNGs
  int width = 640, height = 480;
  int maxFrames = 0;
  std::string avatar;           // a glTF file; empty: the built-in head
  std::string morphs = "auto";  // how FAPs drive it (gltfDriveNamed)
};
int runRender(const RenderOptions& o);
int runAvatarInfo(const std::string& path, const std::string& morphs);
int runAvatarExport(const std::string& out);

struct SynthOptions {
  std::string outDir;
  int frames = 240;
  uint32_t seed = 1;
  // "GAIN,DELAY" (e.g. "0.8,0.4"): the person first copies the avatar through the default
  // enrollment (after the neutral opening), then performs `frames` frames of their own;
  // meta.json's "enrollment" says where.
  std::string imitate;
  SynthVariation variation;  // --head-turn, --winks
};
int runSynth(const SynthOptions& o);

// Empty strings / false: not given on the command line (the config or its default holds).
struct RunOptions {
  std::string config;
  std::string source;
  std::string display;
  bool overlay = false;
  std::string record;
  std::string avatar;  // a glTF file instead of the built-in head ([avatar] file)
  std::string fapOut;
  std::string statsJson;
  std::string model;
  std::string stateDir;
  std::string pidFile;
  bool calibrateFromStart = false;
  bool enrollFromStart = false;
  bool freeRun = false;
  int frames = 0;
};
// Opens the synthetic person `seed` as a live source of `frames` frames (eriface-tools has
// one; the kiosk program passes none and refuses synth: sources).
// What a `synth:` source asks for: seed=N, and imitate=GAIN/DELAY (a visitor who copies
// the default enrollment from the end of the neutral opening, then performs).
struct SynthSpec {
  uint32_t seed = 1;
  int frames = 1200;
  bool imitate = false;
  double gain = 1, delayS = 0.4;
};
using SynthOpener = std::unique_ptr<FrameSource> (*)(const SynthSpec& spec);
int runRun(const RunOptions& o, SynthOpener synth = nullptr);

// Asks the running `eriface run` (by its pid file) to calibrate: SIGUSR1.
int runCalibrate(const std::string& pidFile);
// `eriface enroll [--forget]`: SIGUSR2 to the running instance (with --forget, queued with
// the value kForgetSignalValue).
int runEnroll(const std::string& pidFile, bool forget);
inline constexpr const char* kDefaultPidFile = "/run/eriface/eriface.pid";

struct TrainOptions {
  std::vector<std::string> dataDirs;
  std::string out;
  std::string reportDir;
  std::string svr = "epsilon";
  std::vector<float> theta = {0.96f};  // one for every face region, or upper, lower
  int maxJ = 80;
  std::vector<int> svrSamples = {
      2400};  // one for every SVR, or per region with SVRs: upper face, lower face, mouth flow
  int gridSamples = 900;
  std::vector<int> faps;                       // empty: the engine's default FAPs and head pitch / yaw
  bool mirror = true;                          // also train on every frame mirrored
  bool upperFlow = true;                       // measure the upper face's flow (brows, lids) too
  bool upperFlowAlone = false;                 // brows and lids regress on the upper face's flow alone
  std::string lipsFrom = "mouth";              // FAPs 4, 6, 7: "mouth" (box and flow) or "lower-face"
  std::string jawFrom = "whole-face";          // FAP 3: "whole-face", "lower-face" or "mouth"
  int realWeight = 1;                          // each real person's frame enters training this many times
  double whiten = 1.0;                         // how far the features are whitened (TrainConfig::whiten)
  bool linear = true;                          // a linear term per FAP on the flow features (TrainConfig::linear)
  double linearRidge = 3.0;                    // TrainConfig::linearRidge
  double linearRealShare = 0.9;                // TrainConfig::linearRealShare
  bool linearEyes = true;                      // TrainConfig::linearEyes
  bool linearLidsOwnSide = true;               // TrainConfig::linearLidsOwnSide
  bool linearMouth = true;                     // TrainConfig::linearMouth
  std::string linearFaps = "upper-and-mouth";  // which FAPs get one: that, "all", or a list
  // TrainConfig::residualShare as FAP:SHARE,... or "none" (docs/architecture.md, "The SVR's
  // share beside the linear term").
  static constexpr const char* kDefaultResidualShare = "31:0.5,32:0.5,33:0.75,34:0.75,35:0.75,36:0.75,6:0.75,7:0.75";
  std::string residualShare = kDefaultResidualShare;
  std::string align = "detector";       // the training frames' alignment: the device's ("detector") or meta.json's
  std::string light = "median-halves";  // the ERI's light normalisation: none or median-halves
};
int runTrain(const TrainOptions& o);

struct ReduceOptions {
  std::string model, out;
  std::vector<std::string> dataDirs;
  std::vector<std::string> detectorDirs;  // also taken as the product's alignment finds the face
  std::vector<std::string> keepDirs;      // their frames' support vectors are always kept
  float keepWeight = 10;                  // and their frames weigh this much in the fit
  bool keepSvs = true;                    // their support vectors forced in (else they only join the fit)
  double noise = 0;                       // each sample also with this much noise on every feature
  std::vector<int> budgets = {1500};      // support vectors per SVR group: one value, or one per group
  int every = 4;                          // every N-th frame of each sequence is a sample
  double ridge = 1e-4;
  std::string select = "importance";
  bool mirror = true;
};
int runReduce(const ReduceOptions& o);

struct EvalOptions {
  std::string model;
  std::vector<std::string> dataDirs;
  std::string align = "detector";  // or "oracle" (meta.json eye centres)
  bool json = false;
  std::string dump;         // a CSV of every scored (folder, frame, FAP, label, estimate)
  std::string featuresOut;  // a CSV of every frame's whitened features (folder, frame, f0..)
  // PREFIX.f32 and PREFIX.tsv: per scored frame its labels and the engine's raw input, for
  // experiments outside the project (scripts/ or numpy): see docs/architecture.md.
  std::string inputsOut;
  // Sequences with an enrollment (synth --imitate): enroll on it, then score what follows
  // with the generic model and with the personal model.
  bool enroll = false;
  int enrollFeatures = 10;          // eigen-ERI features the personal model reads
  std::string enrollFit = "ridge";  // or "rescale" (gain and offset of the generic estimate only)
  // A CSV of every enrollment frame the recorder took and every scored frame after it: the
  // personal model's integer input and the labels (for fits tried outside the project).
  std::string enrollDump;
};
int runEval(const EvalOptions& o);
int runEvalEnroll(const EvalOptions& o);  // eval --enroll (enroll_eval.cpp)
int runModelInfo(const std::string& path);

// `eriface-tools label`: the landmark teacher labels a video or stills of one person.
struct LabelOptions {
  std::string input;    // a video, a folder of images, or a text file listing images
  std::string teacher;  // Face Mesh V2 ONNX file
  std::string outDir;
  std::string neutral;  // "A-B" or "A" (0-based frames or stills); empty: the first second / the first still
  std::string overlayDir;
  int overlayEvery = 10;
  int width = 320, height = 240;
  float eyeDistance = 48;   // the neutral face's inter-ocular distance in the output, pixels
  int maxFrames = 0;        // 0: all
  bool raw = false;         // FAPU displacements without the teacher's per-FAP scale
  std::string head = "3d";  // head motion removed in 3-D ("3d") or by an image-plane similarity ("similarity")
};
int runLabel(const LabelOptions& o);

// `eriface-tools compare`: a labelled folder's FAPs against a truth's, frame by frame.
struct CompareOptions {
  std::vector<std::string> truthDirs, labelDirs;  // in pairs; the frames of all pairs are pooled
  bool json = false;
};
int runCompare(const CompareOptions& o);

// `eriface-tools winks`: composite real winks from a labelled clip's blink (winks_cmd.cpp).
struct WinksOptions {
  std::string data, out;
};
int runWinks(const WinksOptions& o);

struct DetectOptions {
  std::string image, video;
  std::string cascade;  // empty: kDefaultFaceCascade
  bool opencv = false;
  bool json = false;
  int maxFrames = 0;
};
int runDetect(const DetectOptions& o);

struct BenchOptions {
  std::string model;  // empty: the default model
  int reps = 7;
  bool json = false;
  // The landmark CNNs timed beside the vision stage (the folder of teacher-mesh/ and
  // teacher/); empty: $ERIFACE_SHARED/models, else ../shared/models; left out when absent.
  std::string teachers;
};
int runBench(const BenchOptions& o);

}  // namespace eriface
