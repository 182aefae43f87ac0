// `eriface render`: the avatar performing a .fap file, as an MJPG .avi or PNG frames.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "avatar/gltf_view.hpp"
#include "cli_error.hpp"
#include "commands.hpp"
#include "fap/fap_file.hpp"
#include "image_file.hpp"
#include "render/avatar_view.hpp"

namespace eriface {

int runRender(const RenderOptions& o) {
  FapSequence seq = readFapFile(o.fapPath);
  if (seq.frames.empty()) throw UsageError(o.fapPath + ": the file has no frames to render");
  std::unique_ptr<AvatarScreen> screen;
  if (o.avatar.empty())
    screen = std::make_unique<AvatarView>(AvatarParams{}, o.width, o.height, 2);
  else
    screen = std::make_unique<GltfView>(loadGltfAvatar(o.avatar), o.width, o.height, 2, gltfDriveNamed(o.morphs));
  AvatarScreen& view = *screen;
  const bool toAvi = o.out.size() > 4 && o.out.substr(o.out.size() - 4) == ".avi";
  cv::VideoWriter writer;
  if (toAvi) {
    std::filesystem::path parent = std::filesystem::path(o.out).parent_path();
    if (!parent.empty()) std::filesystem::create_directories(parent);
    writer.open(o.out, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), seq.fps, cv::Size(o.width, o.height));
    if (!writer.isOpened()) throw std::runtime_error(o.out + ": cannot open for writing an MJPG video");
  } else {
    std::filesystem::create_directories(o.out);
  }
  cv::Mat bgr(o.height, o.width, CV_8UC3);
  const size_t n =
      o.maxFrames > 0 ? std::min<size_t>(seq.frames.size(), static_cast<size_t>(o.maxFrames)) : seq.frames.size();
  auto t0 = std::chrono::steady_clock::now();
  for (size_t i = 0; i < n; ++i) {
    view.render(seq.frames[i]);
    cv::Mat rgba(o.height, o.width, CV_8UC4, const_cast<uint8_t*>(view.rgba().data()));
    cv::cvtColor(rgba, bgr, cv::COLOR_RGBA2BGR);
    if (toAvi)
      writer.write(bgr);
    else {
      char name[32];
      std::snprintf(name, sizeof name, "frame%05zu.png", i);
      writeImageFile((std::filesystem::path(o.out) / name).string(), bgr);
    }
  }
  double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("rendered %zu frames to %s (%.1f frames/s, %s)\n", n, o.out.c_str(), n / s,
              o.avatar.empty() ? "the built-in avatar, headless EGL" : "headless EGL");
  return 0;
}

}  // namespace eriface
