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
#include "detect/registration.hpp"
#include "fap/fap_file.hpp"
#include "pipeline/vision_stage.hpp"

namespace eriface {
namespace {

// A frame's [x, y] entry of meta.json, checked: two finite numbers.
EyePair eyesOf(const nlohmann::json& fm, const std::string& metaPath, size_t i) {
  auto point = [&](const char* key, float& x, float& y) {
    const nlohmann::json& p = fm[key];
    if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number())
      throw UsageError(metaPath + ": frame " + std::to_string(i) + "'s " + key + " is not [x, y] (two numbers)");
    x = p[0].get<float>();
    y = p[1].get<float>();
    if (!std::isfinite(x) || !std::isfinite(y))
      throw UsageError(metaPath + ": frame " + std::to_string(i) + "'s " + key + " is not finite");
  };
  EyePair e;
  point("eye_left", e.leftX, e.leftY);
  point("eye_right", e.rightX, e.rightY);
  return e;
}

// Per frame the eye centres meta.json gives; none for a frame the labeller found no face in
// (label "no_face"). The oracle alignment needs them in every other frame.
std::vector<std::optional<EyePair>> metaEyes(const nlohmann::json& meta, const std::string& metaPath, bool oracle) {
  const nlohmann::json& frames = meta["frames"];
  std::vector<std::optional<EyePair>> out(frames.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    const nlohmann::json& fm = frames[i];
    if (!fm.is_object()) throw UsageError(metaPath + ": frame " + std::to_string(i) + " is not an object");
    const bool noFace = fm.contains("label") && fm["label"].is_string() && fm["label"] == "no_face";
    if (fm.contains("eye_left") || fm.contains("eye_right"))
      out[i] = eyesOf(fm, metaPath, i);
    else if (oracle && !noFace)
      throw UsageError(metaPath + ": frame " + std::to_string(i) + " has no eye_left / eye_right");
  }
  return out;
}

// The device's face cascade, read once. Its parse forks a checking child, so it is first
// read before forEachSequence starts its workers (see parseLbpCascade).
const LbpCascade& deviceCascade() {
  static const LbpCascade loaded = loadLbpCascade(kDefaultFaceCascade);
  return loaded;
}

}  // namespace

LoadedSequence loadSequence(const std::string& dir, const CanonicalGeometry& g, const std::vector<uint16_t>& mask,
                            Alignment alignment, int neutralFrames, std::span<const FlowPatch> flows, EriLight light) {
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
  const bool haveMeta = fs::exists(metaPath);
  if (haveMeta) {
    try {
      std::ifstream in(metaPath);
      meta = nlohmann::json::parse(in);
    } catch (const std::exception& e) {
      throw UsageError(metaPath + ": not valid JSON (" + e.what() + ")");
    }
    if (!meta.is_object() || !meta.contains("frames") || !meta["frames"].is_array())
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
  if (haveMeta && n != static_cast<int>(meta["frames"].size()))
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
  s.eyeTruth.assign(static_cast<size_t>(n), std::nullopt);
  if (haveMeta) {
    s.eyeTruth = metaEyes(meta, metaPath, oracle);
    if (meta.contains("neutral") && meta["neutral"].is_object() && meta["neutral"].contains("block")) {
      const nlohmann::json& b = meta["neutral"]["block"];
      if (!b.is_number_integer() || b.get<int>() < 0 || b.get<int>() > neutralFrames)
        throw UsageError(metaPath + ": \"neutral\": {\"block\"} must be a frame count from 0 to " +
                         std::to_string(neutralFrames));
      s.repeatedNeutral = b.get<int>();
    }
    s.realPerson = meta.contains("labelled_faps");
  }

  // Alignment of every frame: the eye centres meta.json gives (synthetic truth, or the
  // teacher's on real people), or the detector (the face aligner for the neutral opening,
  // then again from the start, registered to the neutral face it gave).
  std::vector<std::optional<Affine>> oracleWhere(static_cast<size_t>(n));
  if (oracle)
    for (int i = 0; i < n; ++i)
      if (s.eyeTruth[static_cast<size_t>(i)])
        oracleWhere[static_cast<size_t>(i)] = similarityFor(g, *s.eyeTruth[static_cast<size_t>(i)]);
  const LbpCascade* cascade = nullptr;
  if (!oracle) cascade = &deviceCascade();
  auto view = [&](int i) {
    const cv::Mat& m = greys[static_cast<size_t>(i)];
    return GreyView{m.data, m.cols, m.rows, static_cast<int>(m.step)};
  };
  // The same vision stage as the device's: its alignment, warp and features.
  VisionStage stage(g, mask, flows, oracle ? nullptr : cascade, greys[0].cols, greys[0].rows, light);
  // False: the oracle has no eye centres for frame i (the teacher found no face there).
  auto warp = [&](int i) {
    if (!oracle) return stage.warp(view(i));
    const auto& w = oracleWhere[static_cast<size_t>(i)];
    return w && stage.warp(view(i), &*w);
  };
  NeutralAccumulator acc(g, stage.patchPixels());
  for (int i = 0; i < neutralFrames; ++i)
    if (warp(i)) acc.add(stage.canonical(), stage.patch());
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
  s.eyesFound.assign(static_cast<size_t>(n), std::nullopt);
  s.yawFound.assign(static_cast<size_t>(n), std::nullopt);
  for (int i = 0; i < n; ++i) {
    std::vector<int16_t> eri;
    if (warp(i)) {
      const AlignResult& a = stage.lastAlignment();
      s.eyesFound[static_cast<size_t>(i)] = eyesOf(a.transform, g);
      if (a.registered) s.yawFound[static_cast<size_t>(i)] = headYawFap(a.transform);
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
                     const std::vector<uint16_t>& mask, Alignment alignment, std::span<const FlowPatch> flows,
                     EriLight light, const std::function<void(size_t, LoadedSequence&)>& use, unsigned threads) {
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
        r.seq = loadSequence(dirs[i], g, mask, alignment, 24, flows, light);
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
  if (alignment == Alignment::Detector && n > 0) (void)deviceCascade();  // before the workers: it forks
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

InputMirror::InputMirror(const CanonicalGeometry& g, const std::vector<uint16_t>& mask, const FlowPatches& flows) {
  std::vector<int> pos(static_cast<size_t>(g.width * g.height), -1);
  for (size_t k = 0; k < mask.size(); ++k) pos[mask[k]] = static_cast<int>(k);
  for (size_t k = 0; k < mask.size(); ++k) {
    const int y = mask[k] / g.width, x = mask[k] % g.width;
    const int m = pos[static_cast<size_t>(y * g.width + (g.width - 1 - x))];
    if (m < 0) throw std::logic_error("the canonical mask is not symmetric");
    from.push_back(static_cast<size_t>(m));
    sign.push_back(1.0f);
  }
  for (const FlowPatch& p : flows) {
    if (p.colBegin + p.colEnd != p.width || 2 * (p.u0 + p.step * p.width / 2) != static_cast<float>(g.width))
      throw std::logic_error("a flow patch's feature window is not centred on the midline");
    const size_t at = from.size();
    const int cx = p.cellsX(), cy = p.cellsY();
    for (int c = 0; c < 2; ++c)
      for (int j = 0; j < cy; ++j)
        for (int i = 0; i < cx; ++i) {
          from.push_back(at + static_cast<size_t>((c * cy + j) * cx + (cx - 1 - i)));
          sign.push_back(c == 0 ? -1.0f : 1.0f);
        }
  }
}

}  // namespace eriface
