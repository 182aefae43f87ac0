// `eriface run`: source -> (ERI engine) -> avatar -> display. This first version drives the
// avatar from the synthetic camera's known FAPs; the ERI engine and the threaded pipeline
// replace that path in later steps.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <string>

#include "cli_error.hpp"
#include "commands.hpp"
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

  std::fprintf(stderr,
               "eriface run: note: the ERI engine is not built yet; the avatar follows the synthetic camera's "
               "known FAPs (source %s)\n",
               o.source.c_str());
  SynthCamera camera(src.seed, frames);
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
  cv::Mat cameraFrame, bgr(480, 640, CV_8UC3);
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < frames; ++i) {
    const SynthCamera::Frame& f = camera.render(i, cameraFrame);
    FapFrame estimate = f.fap;  // the ERI engine's estimate goes here
    if (avatar) {
      avatar->render(estimate);
      if (writer.isOpened()) {
        cv::Mat rgba(480, 640, CV_8UC4, const_cast<uint8_t*>(avatar->rgba().data()));
        cv::cvtColor(rgba, bgr, cv::COLOR_RGBA2BGR);
        writer.write(bgr);
      }
    }
    out.frames.push_back(estimate);
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double fps = frames / secs;
  if (!o.fapOut.empty()) {
    ensureParent(o.fapOut);
    writeFapFile(o.fapOut, out);
  }
  if (!o.statsJson.empty()) {
    ensureParent(o.statsJson);
    nlohmann::json j = {{"frames", frames}, {"seconds", secs}, {"fps", fps}, {"source", o.source},
                        {"display", o.display}, {"fap_source", "synthetic truth (no ERI engine yet)"}};
    std::ofstream(o.statsJson) << j.dump(1) << '\n';
  }
  std::printf("eriface run: %d frames in %.1f s: %.1f frames per second (synthetic camera + avatar, %s)\n", frames,
              secs, fps, o.display.c_str());
  if (!o.record.empty()) std::printf("eriface run: avatar video %s\n", o.record.c_str());
  if (!o.fapOut.empty()) std::printf("eriface run: FAPs %s\n", o.fapOut.c_str());
  return 0;
}

}  // namespace eriface
