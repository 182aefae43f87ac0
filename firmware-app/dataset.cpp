// Loading a labelled sequence: oracle alignment, neutral calibration, fixed-point ERIs.
#include "dataset.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "cli_error.hpp"
#include "fap/fap_file.hpp"

namespace eriface {

const std::vector<int>& defaultEngineFaps() {
  static const std::vector<int> f = {3, 4, 5, 6, 7, 12, 13, 19, 20, 21, 22, 31, 32, 33, 34, 35, 36, 37, 38, 41, 42};
  return f;
}

const std::vector<int>& enginePoseFaps() {
  static const std::vector<int> f = {48, 49};
  return f;
}

LoadedSequence loadSequence(const std::string& dir, const CanonicalGeometry& g, const std::vector<uint16_t>& mask,
                            int neutralFrames) {
  namespace fs = std::filesystem;
  const std::string video = (fs::path(dir) / "video.avi").string(), labels = (fs::path(dir) / "labels.fap").string(),
                    metaPath = (fs::path(dir) / "meta.json").string();
  for (const auto& p : {video, labels, metaPath})
    if (!fs::exists(p)) throw UsageError(p + ": missing (a dataset folder holds video.avi, labels.fap and meta.json)");
  LoadedSequence s;
  s.dir = dir;
  s.labels = readFapFile(labels);
  nlohmann::json meta;
  try {
    std::ifstream in(metaPath);
    meta = nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    throw UsageError(metaPath + ": not valid JSON (" + e.what() + ")");
  }
  if (!meta.contains("frames") || !meta["frames"].is_array())
    throw UsageError(metaPath + ": no \"frames\" array with per-frame eye centres");
  const auto& mf = meta["frames"];
  cv::VideoCapture cap(video);
  if (!cap.isOpened()) throw UsageError(video + ": cannot be opened as a video");
  NeutralAccumulator acc(g);
  std::vector<std::vector<uint8_t>> aligned;
  cv::Mat frame, grey;
  std::vector<uint8_t> canon(static_cast<size_t>(g.width * g.height));
  int n = 0;
  while (cap.read(frame)) {
    if (n >= static_cast<int>(mf.size()) || n >= static_cast<int>(s.labels.frames.size())) {
      ++n;
      continue;
    }
    cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
    const auto& fm = mf[static_cast<size_t>(n)];
    if (!fm.contains("eye_left") || !fm.contains("eye_right"))
      throw UsageError(metaPath + ": frame " + std::to_string(n) + " has no eye_left / eye_right");
    EyePair eyes{fm["eye_left"][0].get<float>(), fm["eye_left"][1].get<float>(), fm["eye_right"][0].get<float>(),
                 fm["eye_right"][1].get<float>()};
    GreyView view{grey.data, grey.cols, grey.rows, static_cast<int>(grey.step)};
    warpToCanonical(view, similarityFor(g, eyes), g, canon);
    aligned.push_back(canon);
    if (n < neutralFrames) acc.add(canon);
    ++n;
  }
  if (n != static_cast<int>(s.labels.frames.size()))
    throw UsageError(labels + ": " + std::to_string(s.labels.frames.size()) + " frames, but " + video + " has " +
                     std::to_string(n));
  if (n != static_cast<int>(mf.size()))
    throw UsageError(metaPath + ": " + std::to_string(mf.size()) + " frames, but " + video + " has " + std::to_string(n));
  if (n < neutralFrames + 1)
    throw UsageError(video + ": " + std::to_string(n) + " frames; a sequence needs a neutral opening of " +
                     std::to_string(neutralFrames) + " frames and more after it");
  for (int i = 0; i < neutralFrames; ++i)
    for (int fap : defaultEngineFaps())
      if (std::fabs(s.labels.frames[static_cast<size_t>(i)].get(fap)) > 1.0f)
        throw UsageError(labels + ": frame " + std::to_string(i) + " is not neutral (FAP " + std::to_string(fap) +
                         " = " + std::to_string(s.labels.frames[static_cast<size_t>(i)].get(fap)) +
                         "); sequences must open with " + std::to_string(neutralFrames) + " neutral frames");
  s.neutral = acc.finish(neutralFrames, mask);
  std::vector<uint16_t> smooth(static_cast<size_t>(g.width * g.height));
  double resid = 0;
  for (int i = 0; i < n; ++i) {
    std::vector<int16_t> eri(mask.size());
    computeEri(aligned[static_cast<size_t>(i)], s.neutral, mask, smooth, eri);
    if (i < neutralFrames)
      for (int16_t v : eri) resid += std::fabs(v / 4096.0 - 1.0);
    s.eriQ12.push_back(std::move(eri));
  }
  s.neutralResidual = resid / (static_cast<double>(neutralFrames) * static_cast<double>(mask.size()));
  return s;
}

}  // namespace eriface
