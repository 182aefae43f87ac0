// Loading a labelled sequence: alignment (oracle or detector), neutral calibration,
// fixed-point ERIs.
#include "dataset.hpp"

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <exception>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <optional>
#include <thread>

#include "cascade/cascade_file.hpp"
#include "cli_error.hpp"
#include "fap/fap_file.hpp"
#include "pipeline/vision_stage.hpp"

namespace eriface {

LoadedSequence loadSequence(const std::string& dir, const CanonicalGeometry& g, const std::vector<uint16_t>& mask,
                            Alignment alignment, int neutralFrames, const FlowPatch* flow) {
  namespace fs = std::filesystem;
  const bool oracle = alignment == Alignment::Oracle;
  const std::string video = (fs::path(dir) / "video.avi").string(), labels = (fs::path(dir) / "labels.fap").string(),
                    metaPath = (fs::path(dir) / "meta.json").string();
  for (const auto& p : {video, labels})
    if (!fs::exists(p)) throw UsageError(p + ": missing (a dataset folder holds video.avi, labels.fap and meta.json)");
  if (oracle && !fs::exists(metaPath))
    throw UsageError(metaPath +
                     ": missing (the oracle alignment reads its eye centres; --align detector does not need it)");
  LoadedSequence s;
  s.dir = dir;
  s.labels = readFapFile(labels);
  nlohmann::json meta;
  if (oracle) {
    try {
      std::ifstream in(metaPath);
      meta = nlohmann::json::parse(in);
    } catch (const std::exception& e) {
      throw UsageError(metaPath + ": not valid JSON (" + e.what() + ")");
    }
    if (!meta.contains("frames") || !meta["frames"].is_array())
      throw UsageError(metaPath + ": no \"frames\" array with per-frame eye centres");
  }
  cv::VideoCapture cap(video);
  if (!cap.isOpened()) throw UsageError(video + ": cannot be opened as a video");
  std::vector<cv::Mat> greys;
  cv::Mat frame;
  while (cap.read(frame)) {
    cv::Mat grey;
    cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
    greys.push_back(grey);
  }
  const int n = static_cast<int>(greys.size());
  if (n != static_cast<int>(s.labels.frames.size()))
    throw UsageError(labels + ": " + std::to_string(s.labels.frames.size()) + " frames, but " + video + " has " +
                     std::to_string(n));
  if (oracle && n != static_cast<int>(meta["frames"].size()))
    throw UsageError(metaPath + ": " + std::to_string(meta["frames"].size()) + " frames, but " + video + " has " +
                     std::to_string(n));
  if (n < neutralFrames + 1)
    throw UsageError(video + ": " + std::to_string(n) + " frames; a sequence needs a neutral opening of " +
                     std::to_string(neutralFrames) + " frames and more after it");
  for (int i = 0; i < neutralFrames; ++i)
    for (int fap : defaultEngineFaps())
      if (std::fabs(s.labels.frames[static_cast<size_t>(i)].get(fap)) > 1.0f)
        throw UsageError(labels + ": frame " + std::to_string(i) + " is not neutral (FAP " + std::to_string(fap) +
                         " = " + std::to_string(s.labels.frames[static_cast<size_t>(i)].get(fap)) +
                         "); sequences must open with " + std::to_string(neutralFrames) + " neutral frames");

  // Alignment of every frame: the oracle's eye centres, or the detector (the face aligner
  // for the neutral opening, then again from the start, registered to the neutral face it gave).
  std::vector<Affine> oracleWhere;
  if (oracle) {
    for (int i = 0; i < n; ++i) {
      const auto& fm = meta["frames"][static_cast<size_t>(i)];
      if (!fm.contains("eye_left") || !fm.contains("eye_right"))
        throw UsageError(metaPath + ": frame " + std::to_string(i) + " has no eye_left / eye_right");
      const EyePair eyes{fm["eye_left"][0].get<float>(), fm["eye_left"][1].get<float>(),
                         fm["eye_right"][0].get<float>(), fm["eye_right"][1].get<float>()};
      oracleWhere.emplace_back(similarityFor(g, eyes));
    }
  }
  const LbpCascade* cascade = nullptr;
  if (!oracle) {
    static const LbpCascade loaded = loadLbpCascade(kDefaultFaceCascade);
    cascade = &loaded;
  }
  auto view = [&](int i) {
    const cv::Mat& m = greys[static_cast<size_t>(i)];
    return GreyView{m.data, m.cols, m.rows, static_cast<int>(m.step)};
  };
  // The same vision stage as the device's: its alignment, warp and features.
  VisionStage stage(g, mask, flow, oracle ? nullptr : cascade, greys[0].cols, greys[0].rows);
  auto given = [&](int i) { return oracle ? &oracleWhere[static_cast<size_t>(i)] : nullptr; };
  NeutralAccumulator acc(g, stage.patchPixels());
  for (int i = 0; i < neutralFrames; ++i)
    if (stage.warp(view(i), given(i))) acc.add(stage.canonical(), stage.patch());
  try {
    s.neutral = acc.finish(neutralFrames / 2, mask);
  } catch (const CalibrationError& e) {
    throw UsageError(video + ": no neutral face: " + e.what() + " (the face was found in " +
                     std::to_string(acc.count()) + " of the first " + std::to_string(neutralFrames) + " frames)");
  }
  stage.applyNeutral(s.neutral);
  stage.restartTracking();
  double resid = 0;
  int residFrames = 0;
  for (int i = 0; i < n; ++i) {
    std::vector<int16_t> eri;
    if (stage.warp(view(i), given(i))) {
      eri.resize(stage.featureSize());
      stage.features(eri);
      if (i < neutralFrames) {
        for (size_t k = 0; k < mask.size(); ++k) resid += std::fabs(eri[k] / 4096.0 - 1.0);
        ++residFrames;
      }
    }
    s.eriQ12.push_back(std::move(eri));  // empty: no face in this frame
  }
  s.neutralResidual = residFrames ? resid / (static_cast<double>(residFrames) * static_cast<double>(mask.size())) : 1.0;
  return s;
}

void forEachSequence(const std::vector<std::string>& dirs, const CanonicalGeometry& g,
                     const std::vector<uint16_t>& mask, Alignment alignment, const FlowPatch* flow,
                     const std::function<void(size_t, LoadedSequence&)>& use, unsigned threads) {
  const size_t n = dirs.size();
  if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
  threads = static_cast<unsigned>(std::min<size_t>(threads, std::max<size_t>(n, 1)));
  struct Slot {
    std::optional<LoadedSequence> seq;
    std::exception_ptr error;
    bool done = false;
  };
  std::vector<Slot> slots(n);
  std::mutex mu;
  std::condition_variable cv;
  // next, stop, using_ and the slots are only touched under mu.
  size_t next = 0;
  bool stop = false;
  // The workers start a sequence only while fewer than 2 x `threads` are loaded ahead of the
  // one being used, so memory holds a few loaded sequences, not the whole set.
  size_t using_ = 0;
  auto worker = [&] {
    for (;;) {
      size_t i;
      {
        std::unique_lock<std::mutex> lock(mu);
        cv.wait(lock, [&] { return stop || next < using_ + 2 * threads || next >= n; });
        if (stop || next >= n) return;
        i = next++;
      }
      Slot r;
      try {
        r.seq = loadSequence(dirs[i], g, mask, alignment, 24, flow);
      } catch (...) {
        r.error = std::current_exception();
      }
      r.done = true;
      {
        std::lock_guard<std::mutex> lock(mu);
        slots[i] = std::move(r);
      }
      cv.notify_all();
    }
  };
  std::vector<std::thread> pool;
  for (unsigned t = 0; t < threads; ++t) pool.emplace_back(worker);
  auto finish = [&] {
    {
      std::lock_guard<std::mutex> lock(mu);
      stop = true;
    }
    cv.notify_all();
    for (auto& t : pool) t.join();
  };
  try {
    for (size_t i = 0; i < n; ++i) {
      Slot r;
      {
        std::unique_lock<std::mutex> lock(mu);
        cv.wait(lock, [&] { return slots[i].done; });
        r = std::move(slots[i]);
        using_ = i + 1;
      }
      cv.notify_all();
      if (r.error) std::rethrow_exception(r.error);
      use(i, *r.seq);
    }
  } catch (...) {
    finish();
    throw;
  }
  finish();
}

}  // namespace eriface
