// `eriface detect`: the faces core's detector finds in an image or a video (box, eye
// centres, confidence), optionally next to cv::CascadeClassifier's on the same cascade.
#include <cstdio>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>
#include <opencv2/videoio.hpp>

#include "cascade/cascade_file.hpp"
#include "cli_error.hpp"
#include "commands.hpp"
#include "detect/face_tracker.hpp"

namespace eriface {

namespace {

// The detector's frame limits, said with the file's name (its own error does not know it).
void checkFrameSize(const std::string& what, int w, int h, const LbpCascade& c) {
  if (w < c.windowWidth || h < c.windowHeight)
    throw UsageError(what + ": " + std::to_string(w) + "x" + std::to_string(h) +
                     " pixels is smaller than the face detector's window (" + std::to_string(c.windowWidth) + "x" +
                     std::to_string(c.windowHeight) + ")");
  if (w > 4096 || h > 4096)
    throw UsageError(what + ": " + std::to_string(w) + "x" + std::to_string(h) +
                     " pixels is larger than the detector takes (4096x4096): scale it down");
}

nlohmann::json boxJson(const Box& b) { return {b.x, b.y, b.width, b.height}; }

nlohmann::json opencvFaces(cv::CascadeClassifier& cc, const cv::Mat& grey) {
  std::vector<cv::Rect> faces;
  cc.detectMultiScale(grey, faces, 1.1, 3);
  nlohmann::json a = nlohmann::json::array();
  for (const auto& r : faces) a.push_back({{"box", {r.x, r.y, r.width, r.height}}});
  return a;
}

}  // namespace

int runDetect(const DetectOptions& o) {
  if (o.image.empty() == o.video.empty()) throw UsageError("detect: give exactly one of --image F or --video F");
  const std::string cascadePath = o.cascade.empty() ? kDefaultFaceCascade : o.cascade;
  LbpCascade cascade;
  try {
    cascade = loadLbpCascade(cascadePath);
  } catch (const CascadeError& e) {
    throw UsageError(std::string("detect: ") + e.what());
  }
  std::unique_ptr<cv::CascadeClassifier> cc;
  if (o.opencv) cc = std::make_unique<cv::CascadeClassifier>(cascadePath);
  nlohmann::json out;
  if (!o.image.empty()) {
    const cv::Mat grey = cv::imread(o.image, cv::IMREAD_GRAYSCALE);
    if (grey.empty()) throw UsageError(o.image + ": cannot be read as an image");
    checkFrameSize(o.image, grey.cols, grey.rows, cascade);
    LbpDetector det(cascade, grey.cols, grey.rows);
    EyeLocator eyes;
    const GreyView v{grey.data, grey.cols, grey.rows, static_cast<int>(grey.step)};
    nlohmann::json faces = nlohmann::json::array();
    for (const Detection& d : det.detect(v)) {
      const EyeEstimate e = eyes.locate(v, d.box);
      faces.push_back({{"box", boxJson(d.box)},
                       {"eye_left", {e.eyes.leftX, e.eyes.leftY}},
                       {"eye_right", {e.eyes.rightX, e.eyes.rightY}},
                       {"neighbors", d.neighbors}});
    }
    out = {{"image", o.image}, {"width", grey.cols}, {"height", grey.rows}, {"faces", faces}};
    if (cc) out["opencv"] = opencvFaces(*cc, grey);
    if (o.json) {
      std::printf("%s\n", out.dump(1).c_str());
      return 0;
    }
    std::printf("%s: %dx%d, %zu face(s)\n", o.image.c_str(), grey.cols, grey.rows, faces.size());
    for (const auto& f : faces)
      std::printf("  box %d,%d %dx%d  eyes (%.1f, %.1f) (%.1f, %.1f)  neighbors %d\n", f["box"][0].get<int>(),
                  f["box"][1].get<int>(), f["box"][2].get<int>(), f["box"][3].get<int>(), f["eye_left"][0].get<float>(),
                  f["eye_left"][1].get<float>(), f["eye_right"][0].get<float>(), f["eye_right"][1].get<float>(),
                  f["neighbors"].get<int>());
    if (cc) {
      std::printf("  OpenCV: %zu face(s)\n", out["opencv"].size());
      for (const auto& f : out["opencv"])
        std::printf("  box %d,%d %dx%d\n", f["box"][0].get<int>(), f["box"][1].get<int>(), f["box"][2].get<int>(),
                    f["box"][3].get<int>());
    }
    return 0;
  }
  cv::VideoCapture cap(o.video);
  if (!cap.isOpened()) throw UsageError(o.video + ": cannot be opened as a video");
  cv::Mat frame, grey;
  std::unique_ptr<FaceTracker> tracker;
  nlohmann::json frames = nlohmann::json::array();
  int i = 0, found = 0;
  while (cap.read(frame) && (o.maxFrames <= 0 || i < o.maxFrames)) {
    cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
    if (!tracker) {
      checkFrameSize(o.video, grey.cols, grey.rows, cascade);
      tracker = std::make_unique<FaceTracker>(cascade, grey.cols, grey.rows);
    }
    const FaceObservation& f = tracker->update({grey.data, grey.cols, grey.rows, static_cast<int>(grey.step)});
    nlohmann::json j = {{"frame", i},
                        {"state", faceStateName(f.state)},
                        {"problem", faceProblemName(f.problem)},
                        {"faces_in_frame", f.facesInFrame},
                        {"full_search", f.fullSearch}};
    if (f.state == FaceState::Tracking) {
      ++found;
      j["box"] = boxJson(f.box);
      j["eye_left"] = {f.eyes.leftX, f.eyes.leftY};
      j["eye_right"] = {f.eyes.rightX, f.eyes.rightY};
      j["neighbors"] = f.neighbors;
    }
    if (cc) j["opencv"] = opencvFaces(*cc, grey);
    if (!o.json) {
      std::printf("%5d %-9s", i, faceStateName(f.state));
      if (f.state == FaceState::Tracking)
        std::printf(" box %d,%d %dx%d eyes (%.1f, %.1f) (%.1f, %.1f)%s", f.box.x, f.box.y, f.box.width, f.box.height,
                    f.eyes.leftX, f.eyes.leftY, f.eyes.rightX, f.eyes.rightY, f.fullSearch ? " [full search]" : "");
      else
        std::printf(" %s", faceProblemName(f.problem));
      if (cc) std::printf("  OpenCV: %zu", j["opencv"].size());
      std::printf("\n");
    }
    frames.push_back(j);
    ++i;
  }
  if (i == 0) throw UsageError(o.video + ": no frames");
  if (o.json)
    std::printf("%s\n", nlohmann::json({{"video", o.video}, {"frames", frames}}).dump(1).c_str());
  else
    std::printf("%s: a face in %d of %d frames\n", o.video.c_str(), found, i);
  return 0;
}

}  // namespace eriface
