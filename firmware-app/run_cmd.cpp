// `eriface run`: source -> face tracker and alignment -> ERI engine -> avatar -> display.
// This version is a single loop (the threaded pipeline comes with its own issue); the
// neutral face is the first second of the source.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <string>

#include "accuracy.hpp"
#include "cli_error.hpp"
#include "detect/cascade_file.hpp"
#include "detect/face_aligner.hpp"
#include "commands.hpp"
#include "eri/eri.hpp"
#include "eri/model.hpp"
#include "fap/fap_file.hpp"
#include "render/avatar_view.hpp"
#include "synth/synth_camera.hpp"

namespace eriface {
namespace {

struct SourceSpec {
  uint32_t seed = 1;
};

SourceSpec parseSource(const std::string& s) {
  SourceSpec spec;
  if (s == "synth") return spec;
  if (s.rfind("synth:", 0) == 0) {
    const std::string args = s.substr(6);
    if (args.rfind("seed=", 0) != 0)
      throw UsageError("--source " + s + ": expected synth:seed=N");
    try {
      size_t used = 0;
      unsigned long v = std::stoul(args.substr(5), &used);
      if (used != args.size() - 5 || v > 0xFFFFFFFFul) throw std::invalid_argument("");
      spec.seed = static_cast<uint32_t>(v);
    } catch (const std::exception&) {
      throw UsageError("--source " + s + ": the seed must be a non-negative integer");
    }
    return spec;
  }
  throw UsageError("--source " + s +
                   ": this build supports synth:seed=N; file:, v4l2: and libcamera: sources are not built yet");
}

void ensureParent(const std::string& path) {
  auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent);
}

}  // namespace

int runRun(const RunOptions& o) {
  const SourceSpec src = parseSource(o.source);
  if (o.display != "headless" && o.display != "none")
    throw UsageError("--display " + o.display + ": this build supports headless and none (kms comes later)");
  if (!o.record.empty() && o.display == "none")
    throw UsageError("--record needs --display headless (nothing is rendered with --display none)");
  const int frames = o.frames > 0 ? o.frames : 240;

  const EriModel model = readModelFile(o.model);
  EriEngine engine(model);
  const CanonicalGeometry& g = model.geometry;
  const std::vector<int> faps = model.faps();
  std::fprintf(stderr,
               "eriface run: model %s (%zu FAPs); face found and aligned by the LBP tracker, eye locator and "
               "registration to the neutral face; head roll from the alignment, pitch and yaw from the model%s; the "
               "first second is the neutral face\n",
               o.model.c_str(), faps.size(),
               std::find(faps.begin(), faps.end(), 49) == faps.end() ? " (this model has none: held at 0)" : "");
  SynthCamera camera(src.seed, frames);
  LbpCascade cascade;
  try {
    cascade = loadLbpCascade(kDefaultFaceCascade);
  } catch (const CascadeError& e) {
    throw std::runtime_error(std::string(e.what()) + " (install Debian's opencv-data)");
  }
  FaceAligner aligner(cascade, g, SynthCamera::kWidth, SynthCamera::kHeight);
  std::unique_ptr<AvatarView> avatar;
  if (o.display == "headless") avatar = std::make_unique<AvatarView>(AvatarParams{}, 640, 480, 2);
  cv::VideoWriter writer;
  if (!o.record.empty()) {
    ensureParent(o.record);
    writer.open(o.record, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), SynthCamera::kFps, cv::Size(640, 480));
    if (!writer.isOpened()) throw std::runtime_error(o.record + ": cannot open for writing an MJPG video");
  }
  FapSequence out;
  out.name = "eriface_run";
  out.fps = SynthCamera::kFps;
  out.frames.reserve(static_cast<size_t>(frames));
  const int calibrationFrames = static_cast<int>(SynthCamera::kFps);
  NeutralAccumulator neutral(g);
  NeutralRecord record;
  std::vector<uint8_t> canon(static_cast<size_t>(g.width * g.height));
  std::vector<uint16_t> smooth(canon.size());
  std::vector<int16_t> eri(model.mask.size());
  std::vector<float> estimate(faps.size());
  // Closed-loop accuracy against the synthetic truth.
  std::vector<FapAccuracy> accuracy(faps.size() + 1);  // the model's FAPs, then roll
  cv::Mat cameraFrame, grey, bgr(480, 640, CV_8UC3);
  const auto t0 = std::chrono::steady_clock::now();
  int noFace = 0, calibrated = 0;
  FapFrame shown;  // what the avatar shows: the last fresh estimate, held while no face is seen
  for (int i = 0; i < frames; ++i) {
    const SynthCamera::Frame& f = camera.render(i, cameraFrame);
    cv::cvtColor(cameraFrame, grey, cv::COLOR_BGR2GRAY);
    const GreyView view{grey.data, grey.cols, grey.rows, static_cast<int>(grey.step)};
    const AlignResult a = aligner.align(view);
    if (!a.ok) ++noFace;
    if (a.ok) warpToCanonical(view, a.transform, g, canon);
    if (i < calibrationFrames) {
      if (a.ok) neutral.add(canon);
      if (i + 1 == calibrationFrames) {
        try {
          record = neutral.finish(calibrationFrames / 2, model.mask);
          aligner.setReference(record);
          calibrated = neutral.count();
        } catch (const CalibrationError& e) {
          throw std::runtime_error(std::string("calibration: ") + e.what() + " (no face in the first second of " +
                                   o.source + ")");
        }
      }
    } else if (a.ok) {
      computeEri(canon, record, model.mask, smooth, eri);
      engine.estimate(eri, estimate);
      shown = FapFrame{};
      for (size_t k = 0; k < faps.size(); ++k) {
        shown.set(faps[k], std::round(estimate[k]));
        accuracy[k].add(f.fap.get(faps[k]), estimate[k]);
      }
      // Roll: FAP 50 is counter-clockwise positive, image y points down.
      shown.set(50, std::round(-a.roll * 1e5f));
      accuracy.back().add(f.fap.get(50), -a.roll * 1e5f);
    }
    if (avatar) {
      avatar->render(shown);
      if (writer.isOpened()) {
        cv::Mat rgba(480, 640, CV_8UC4, const_cast<uint8_t*>(avatar->rgba().data()));
        cv::cvtColor(rgba, bgr, cv::COLOR_RGBA2BGR);
        writer.write(bgr);
      }
    }
    out.frames.push_back(shown);
  }
  double rSum = 0;
  int rCount = 0;
  nlohmann::json pose = nlohmann::json::object();
  for (size_t k = 0; k < accuracy.size(); ++k) {
    const int fap = k < faps.size() ? faps[k] : 50;
    if (fap >= 48 && fap <= 50) {  // head pose, reported apart: RMS in degrees
      pose[std::to_string(fap)] = {{"rms_deg", accuracy[k].rmse() * 1e-5 * 180 / 3.14159265}, {"r", accuracy[k].r()}};
      continue;
    }
    if (accuracy[k].rDefined()) {
      rSum += accuracy[k].r();
      ++rCount;
    }
  }
  const double meanR = rCount ? rSum / rCount : 0.0;
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double fps = frames / secs;
  if (!o.fapOut.empty()) {
    ensureParent(o.fapOut);
    writeFapFile(o.fapOut, out);
  }
  if (!o.statsJson.empty()) {
    ensureParent(o.statsJson);
    nlohmann::json j = {{"frames", frames},          {"seconds", secs},       {"fps", fps},
                        {"source", o.source},        {"display", o.display},  {"model", o.model},
                        {"mean_r_vs_truth", meanR},  {"faps_scored", rCount}, {"calibration_frames", calibrated},
                        {"frames_without_face", noFace}, {"head_pose_vs_truth", pose}};
    std::ofstream(o.statsJson) << j.dump(1) << '\n';
  }
  std::printf("eriface run: %d frames in %.1f s: %.1f frames per second (synthetic camera + face tracking + ERI "
              "engine%s); %d frames without a usable face\n",
              frames, secs, fps, avatar ? " + headless avatar" : ", no display", noFace);
  for (const auto& [fap, v] : pose.items())
    std::printf("eriface run: head pose FAP %s against the truth: RMS %.2f degrees, r %.3f\n", fap.c_str(),
                v["rms_deg"].get<double>(), v["r"].get<double>());
  if (rCount > 0)
    std::printf("eriface run: estimated FAPs against the synthetic truth: mean Pearson r %.3f over %d FAPs\n", meanR,
                rCount);
  else
    std::printf("eriface run: no FAP of the synthetic truth varied after calibration: no accuracy to report\n");
  if (!o.record.empty()) std::printf("eriface run: avatar video %s\n", o.record.c_str());
  if (!o.fapOut.empty()) std::printf("eriface run: FAPs %s\n", o.fapOut.c_str());
  return 0;
}

}  // namespace eriface
