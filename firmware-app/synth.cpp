// `eriface synth`: a synthetic person rendered through the avatar renderer, with the FAPs
// that drive it written as the truth. Identity, environment and motion follow the seed.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "cli_error.hpp"
#include "commands.hpp"
#include "fap/fap_file.hpp"
#include "pipeline/enrollment.hpp"
#include "render/avatar_view.hpp"
#include "storage/storage.hpp"
#include "synth/synth_camera.hpp"
#include "synth/synth_script.hpp"
#include "util/rng.hpp"

namespace eriface {

int runSynth(const SynthOptions& o) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(o.outDir, ec);
  if (ec) throw UsageError(o.outDir + ": cannot create the output folder (" + ec.message() + ")");

  // --imitate: the enrollment copied first, then the person's own performance.
  int total = o.frames, enrollStart = 0, enrollFrames = 0;
  ImitationParams ip;
  std::vector<SynthFrame> script;
  if (!o.imitate.empty() && (o.variation.headTurn != 1.0 || o.variation.winks))
    throw UsageError(
        "synth: --head-turn or --winks with --imitate: an imitating visitor follows the enrollment's "
        "script; give one or the other");
  if (!o.imitate.empty()) {
    char* end = nullptr;
    ip.gain = std::strtod(o.imitate.c_str(), &end);
    if (end == o.imitate.c_str() || *end != ',') throw UsageError("synth: --imitate GAIN,DELAY, e.g. 0.8,0.4");
    const char* d = end + 1;
    ip.delayS = std::strtod(d, &end);
    if (end == d || *end != '\0' || !(ip.gain > 0.1 && ip.gain < 3) || !(ip.delayS >= 0 && ip.delayS < 3))
      throw UsageError("synth: --imitate GAIN,DELAY: a gain in 0.1-3 and a delay in 0-3 s, e.g. 0.8,0.4");
    const EnrollmentPlan plan = makeEnrollmentPlan();
    script = imitationPerformance(o.seed, plan, ip, o.frames, SynthCamera::kFps);
    enrollStart = kImitationLeadFrames;
    enrollFrames = static_cast<int>(script.size()) - kImitationLeadFrames - o.frames;
    total = static_cast<int>(script.size());
  } else {
    script = synthPerformance(o.seed, o.frames, SynthCamera::kFps, o.variation);
  }
  SynthCamera cam(o.seed, std::move(script));
  const std::string videoPath = (fs::path(o.outDir) / "video.avi").string();
  cv::VideoWriter writer(videoPath, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), SynthCamera::kFps,
                         cv::Size(SynthCamera::kWidth, SynthCamera::kHeight));
  if (!writer.isOpened()) throw std::runtime_error(videoPath + ": cannot open for writing an MJPG video");

  FapSequence labels;
  labels.name = "eriface_synth_seed_" + std::to_string(o.seed);
  labels.fps = SynthCamera::kFps;
  nlohmann::json frames = nlohmann::json::array();
  cv::Mat bgr;
  const bool interactive = isatty(STDERR_FILENO) != 0;  // progress only on a terminal
  for (int i = 0; i < total; ++i) {
    const SynthCamera::Frame& f = cam.render(i, bgr);
    writer.write(bgr);
    labels.frames.push_back(f.fap);
    frames.push_back({{"index", i},
                      {"label", f.label},
                      {"face_box", {f.faceBox[0], f.faceBox[1], f.faceBox[2], f.faceBox[3]}},
                      {"eye_left", {f.eyeLeft[0], f.eyeLeft[1]}},
                      {"eye_right", {f.eyeRight[0], f.eyeRight[1]}}});
    if (interactive && ((i + 1) % 24 == 0 || i + 1 == total)) {
      std::fprintf(stderr, "\rsynth: %d/%d frames", i + 1, total);
      std::fflush(stderr);
    }
  }
  if (interactive) std::fprintf(stderr, "\n");
  writer.release();
  writeFileAtomically((fs::path(o.outDir) / "labels.fap").string(), formatFap(labels));

  nlohmann::json meta = cam.describe();
  meta["frames"] = frames;
  meta["frame_count"] = total;
  if (o.variation.headTurn != 1.0) meta["head_turn_scale"] = o.variation.headTurn;
  if (o.variation.winks) meta["winks"] = true;
  if (enrollFrames > 0)
    meta["enrollment"] = {{"start_frame", enrollStart},
                          {"frames", enrollFrames},
                          {"plan", "default"},
                          {"gain", ip.gain},
                          {"delay_s", ip.delayS}};
  meta["conventions"] = {
      {"eye_left", "the face's own left eye (image right): its pupil, FDP 3.5, pixels"},
      {"eye_right", "the face's own right eye (image left): its pupil, FDP 3.6, pixels"},
      {"face_box",
       "[x, y, width, height] in pixels: a square centred between the eyes, side 1.6 x eye distance, "
       "top 0.57 x eye distance above the eye line (the framing of OpenCV's LBP frontal face cascade)"}};
  writeFileAtomically((fs::path(o.outDir) / "meta.json").string(), meta.dump(1) + '\n');
  std::printf("synth: wrote %d frames (%dx%d, %g fps) of seed %u to %s\n", total, SynthCamera::kWidth,
              SynthCamera::kHeight, SynthCamera::kFps, o.seed, o.outDir.c_str());
  return 0;
}

}  // namespace eriface
