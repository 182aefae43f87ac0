// The landmark teacher: MediaPipe's Face Mesh V2 (478 points, an ONNX file kept outside the
// project, e.g. ../shared/models/teacher-mesh/face_landmarks_detector_fp32_cv46.onnx) run
// through OpenCV's DNN module. It labels real people offline (`eriface-tools label`) and
// scores the engine on them; it never runs on the device.
#pragma once

#include <array>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <stdexcept>
#include <string>

#include "teacher/mesh_points.hpp"

namespace eriface {

class TeacherError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The rotated square the mesh sees: centre, side (pixels) and angle (radians, of the eye
// line against the image's x axis).
struct MeshRoi {
  float cx = 0, cy = 0, side = 0, angle = 0;
};

struct MeshResult {
  MeshLandmarks points;  // image pixels (pixel centres at integers)
  // Each point's depth in image pixels (the network's z, scaled as x and y are; larger is
  // farther from the camera): for removing the head's 3-D motion (teacher/head_pose).
  std::array<float, kMeshPoints> depth{};
  float presence = 0;  // the network's face-presence probability (sigmoid of its logit)
  MeshRoi roi;         // the square this result was computed in
  MeshRoi next;        // the square its points give (MediaPipe's landmarks-to-ROI rule)
};

class FaceMeshTeacher {
 public:
  // Reads the ONNX file and the face cascades OpenCV ships (opencv-data). Throws
  // TeacherError naming the file when it is missing or not a network OpenCV can run.
  explicit FaceMeshTeacher(const std::string& onnxPath);
  ~FaceMeshTeacher();
  FaceMeshTeacher(const FaceMeshTeacher&) = delete;
  FaceMeshTeacher& operator=(const FaceMeshTeacher&) = delete;

  // A still or a video's first frame: the largest face of the LBP cascade (then the Haar
  // one), then `passes` mesh passes, each in the square the previous one gave. Nothing when
  // no cascade finds a face.
  std::optional<MeshResult> detect(const cv::Mat& bgr, int passes = 3);
  // Video: start from the previous frame's square (its `next`).
  MeshResult track(const cv::Mat& bgr, const MeshRoi& from, int passes = 2);
  // One forward pass in the square `roi`.
  MeshResult run(const cv::Mat& bgr, const MeshRoi& roi);

  static MeshRoi roiFromPoints(const MeshLandmarks& p);
  // The largest face box of OpenCV's cascades (x, y, w, h), if any.
  std::optional<cv::Rect> findFace(const cv::Mat& bgr);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace eriface
