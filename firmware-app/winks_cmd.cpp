// `eriface-tools winks`: real winks made from a labelled clip of a real person, who (as every
// real person in the shared data) only ever closes both eyes together. The clip's strongest
// blink and the nearest frame with both eyes open are joined at the face's midline: the
// blink's half on one side, the open frame's on the other (blended over 6 pixels), which
// is a wink of that person, in that light, with the eye's own labels (the closed lid's
// from the blink, the open lid's from the open frame). The output is a dataset in the
// layout of label's (the clip's neutral block, then a wink of the face's left eye, the open
// frame, a wink of its right eye, the open frame, the blink, the open frame; ten frames
// each) for eval, whose "winks" then say whether the estimates tell the eyes apart.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "cli_error.hpp"
#include "commands.hpp"
#include "fap/fap_file.hpp"
#include "storage/storage.hpp"

namespace eriface {

namespace {

namespace fs = std::filesystem;

constexpr float kClosed = 900, kOpen = 150;  // FAPU: a blink's lids above, an open frame's within
constexpr int kNearest = 12;                 // the open frame within half a second of the blink
constexpr int kHold = 10;                    // frames of each part
constexpr int kNeutralFrames = 24;           // what train and eval take as the neutral opening

// The image's columns past the face's midline (image right: the face's left) from `right`,
// the others from `left`, blended over 6 pixels about `midX`.
cv::Mat joinAt(const cv::Mat& left, const cv::Mat& right, double midX) {
  cv::Mat out(left.size(), left.type());
  for (int y = 0; y < left.rows; ++y)
    for (int x = 0; x < left.cols; ++x) {
      const double a = std::clamp((x + 0.5 - (midX - 3)) / 6.0, 0.0, 1.0);
      const cv::Vec3b l = left.at<cv::Vec3b>(y, x), r = right.at<cv::Vec3b>(y, x);
      cv::Vec3b& o = out.at<cv::Vec3b>(y, x);
      for (int c = 0; c < 3; ++c) o[c] = cv::saturate_cast<uint8_t>((1 - a) * l[c] + a * r[c]);
    }
  return out;
}

nlohmann::json readMeta(const std::string& path) {
  try {
    std::ifstream in(path);
    if (!in) throw UsageError(path + ": missing (the folder must be one label wrote)");
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw UsageError(path + ": not valid JSON (" + e.what() + ")");
  }
}

}  // namespace

int runWinks(const WinksOptions& o) {
  const std::string metaPath = (fs::path(o.data) / "meta.json").string();
  const nlohmann::json meta = readMeta(metaPath);
  const FapSequence labels = readFapFile((fs::path(o.data) / "labels.fap").string());
  if (!meta.contains("frames") || !meta["frames"].is_array() || meta["frames"].size() != labels.frames.size())
    throw UsageError(metaPath + ": needs \"frames\", one per frame of labels.fap (a folder label or synth wrote)");
  // The neutral frames a dataset opens with: label's block, or synth's first second.
  int block = kNeutralFrames;
  if (meta.contains("neutral") && meta["neutral"].is_object() && meta["neutral"].contains("block")) {
    const nlohmann::json& b = meta["neutral"]["block"];
    if (!b.is_number_integer() || b.get<int>() < 1 || b.get<int>() > kNeutralFrames)
      throw UsageError(metaPath + ": \"neutral\": {\"block\"} must be a frame count from 1 to " +
                       std::to_string(kNeutralFrames));
    block = b.get<int>();
  }
  const int n = static_cast<int>(labels.frames.size());
  auto lids = [&](int i, float& l, float& r) {
    const FapFrame& f = labels.frames[static_cast<size_t>(i)];
    if (!f.has(19) || !f.has(20)) return false;
    l = f.get(19), r = f.get(20);
    return true;
  };
  if (meta.contains("source_kind") && meta["source_kind"] != "video")
    throw UsageError(o.data + ": not labelled from a clip (source_kind " + meta["source_kind"].dump() +
                     "): two stills' heads differ, so their halves do not join; give a clip's folder");
  // The strongest blink that has a frame with both eyes open near it.
  std::vector<std::pair<float, int>> blinks;
  float l = 0, r = 0;
  for (int i = block; i < n; ++i)
    if (lids(i, l, r) && l > kClosed && r > kClosed) blinks.emplace_back(-(l + r), i);
  if (blinks.empty())
    throw UsageError(o.data + ": no blink (both upper lids labelled above " + std::to_string(int(kClosed)) +
                     " FAPU) to make winks from");
  std::sort(blinks.begin(), blinks.end());
  int blink = -1, open = -1;
  for (const auto& [strength, b] : blinks) {
    for (int d = 1; d <= kNearest && open < 0; ++d)
      for (int i : {b - d, b + d})
        if (open < 0 && i >= block && i < n && lids(i, l, r) && std::fabs(l) < kOpen && std::fabs(r) < kOpen) open = i;
    if (open >= 0) {
      blink = b;
      break;
    }
  }
  if (open < 0)
    throw UsageError(o.data + ": no blink with a frame of both eyes open (upper lids within " +
                     std::to_string(int(kOpen)) + " FAPU) within " + std::to_string(kNearest) + " frames of it");
  const nlohmann::json& bm = meta["frames"][static_cast<size_t>(blink)];
  auto eyeX = [&](const char* key) {
    const nlohmann::json& p = bm.is_object() && bm.contains(key) ? bm[key] : nlohmann::json();
    if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number())
      throw UsageError(metaPath + ": frame " + std::to_string(blink) + "'s " + key + " is not [x, y] (two numbers)");
    return p[0].get<double>();
  };
  const double midX = 0.5 * (eyeX("eye_left") + eyeX("eye_right"));

  const std::string video = (fs::path(o.data) / "video.avi").string();
  cv::VideoCapture cap(video);
  if (!cap.isOpened()) throw UsageError(video + ": cannot be opened as a video");
  std::vector<cv::Mat> frames;
  for (cv::Mat f; cap.read(f);) frames.push_back(f.clone());
  if (static_cast<int>(frames.size()) != n)
    throw UsageError(video + ": " + std::to_string(frames.size()) + " frames, labels.fap has " + std::to_string(n));

  float bl = 0, br = 0, ol = 0, orr = 0;
  lids(blink, bl, br);
  lids(open, ol, orr);
  const cv::Mat& shut = frames[static_cast<size_t>(blink)];
  const cv::Mat& seen = frames[static_cast<size_t>(open)];
  struct Part {
    cv::Mat image;
    float left, right;  // FAP 19, 20
  };
  const std::vector<Part> parts = {{joinAt(seen, shut, midX), bl, orr},
                                   {seen, ol, orr},
                                   {joinAt(shut, seen, midX), ol, br},
                                   {seen, ol, orr},
                                   {shut, bl, br},
                                   {seen, ol, orr}};
  fs::create_directories(o.out);
  const std::string outVideo = (fs::path(o.out) / "video.avi").string();
  cv::VideoWriter writer(outVideo, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), labels.fps, shut.size());
  if (!writer.isOpened()) throw std::runtime_error(outVideo + ": cannot open for writing an MJPG video");
  FapSequence out;
  out.name = "eriface_winks";
  out.fps = labels.fps;
  nlohmann::json outFrames = nlohmann::json::array();
  auto eyesOf = [&](const nlohmann::json& f) {
    nlohmann::json e = nlohmann::json::object();
    if (f.contains("eye_left") && f.contains("eye_right"))
      e = {{"eye_left", f["eye_left"]}, {"eye_right", f["eye_right"]}};
    return e;
  };
  for (int i = 0; i < block; ++i) {  // the clip's own neutral block
    writer.write(frames[static_cast<size_t>(i)]);
    FapFrame z;
    z.set(19, 0);
    z.set(20, 0);
    out.frames.push_back(z);
    outFrames.push_back(eyesOf(meta["frames"][static_cast<size_t>(i)]));
  }
  for (const Part& p : parts)
    for (int k = 0; k < kHold; ++k) {
      writer.write(p.image);
      FapFrame f;
      f.set(19, p.left);
      f.set(20, p.right);
      out.frames.push_back(f);
      outFrames.push_back(eyesOf(bm));
    }
  writer.release();
  writeFileAtomically((fs::path(o.out) / "labels.fap").string(), formatFap(out));
  nlohmann::json m;
  m["source"] = o.data;
  m["source_kind"] = "composite winks";
  m["composite"] = {{"blink_frame", blink},
                    {"open_frame", open},
                    {"midline_x", midX},
                    {"hold_frames", kHold},
                    {"parts",
                     {"wink of the face's left eye (FAP 19)", "open", "wink of the face's right eye (FAP 20)", "open",
                      "blink", "open"}}};
  m["fps"] = labels.fps;
  m["frame_count"] = out.frames.size();
  m["labelled_faps"] = {19, 20};
  m["neutral"] = {{"block", block}};
  m["frames"] = std::move(outFrames);
  writeFileAtomically((fs::path(o.out) / "meta.json").string(), m.dump() + '\n');
  std::printf(
      "winks: %s: the blink at frame %d (upper lids %.0f / %.0f) beside the open frame %d (%.0f / %.0f), to %s\n",
      o.data.c_str(), blink, bl, br, open, ol, orr, o.out.c_str());
  return 0;
}

}  // namespace eriface
