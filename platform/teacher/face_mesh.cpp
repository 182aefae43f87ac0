// Face Mesh V2 through cv::dnn. The pre- and post-processing follow the model's published
// pipeline: a rotated square crop warped to 256 x 256 (bilinear, replicated border), RGB in
// [0, 1], 478 (x, y, z) points in crop pixels, refined by re-cropping on the points.
#include "teacher/face_mesh.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>

namespace eriface {
namespace {

constexpr int kCrop = 256;
constexpr const char* kLbp = "/usr/share/opencv4/lbpcascades/lbpcascade_frontalface_improved.xml";
constexpr const char* kHaar = "/usr/share/opencv4/haarcascades/haarcascade_frontalface_alt2.xml";

// Crop (continuous) -> image (continuous): c + k(x - 128) ex + k(y - 128) ey.
cv::Matx23d cropToImage(const MeshRoi& r) {
  const double k = r.side / kCrop, c = std::cos(r.angle), s = std::sin(r.angle);
  return {k * c, -k * s, r.cx - k * (c - s) * kCrop / 2, k * s, k * c, r.cy - k * (s + c) * kCrop / 2};
}

}  // namespace

struct FaceMeshTeacher::Impl {
  cv::dnn::Net net;
  cv::CascadeClassifier lbp, haar;
  cv::Mat crop, blob;
};

FaceMeshTeacher::FaceMeshTeacher(const std::string& onnxPath) : impl_(std::make_unique<Impl>()) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_regular_file(onnxPath, ec))
    throw TeacherError(onnxPath +
                       ": no such file (the Face Mesh V2 teacher, face_landmarks_detector_fp32_cv46.onnx; see "
                       "scripts/label-realfaces.sh for where it is kept)");
  try {
    impl_->net = cv::dnn::readNetFromONNX(onnxPath);
  } catch (const cv::Exception& e) {
    throw TeacherError(onnxPath + ": OpenCV cannot read it as an ONNX network (" + e.msg +
                       "); OpenCV 4.6 needs the _fp32_cv46 file");
  }
  if (impl_->net.empty()) throw TeacherError(onnxPath + ": an empty network");
  if (!impl_->lbp.load(kLbp)) throw TeacherError(std::string(kLbp) + ": cannot be loaded (install opencv-data)");
  if (!impl_->haar.load(kHaar)) throw TeacherError(std::string(kHaar) + ": cannot be loaded (install opencv-data)");
}

FaceMeshTeacher::~FaceMeshTeacher() = default;

MeshResult FaceMeshTeacher::run(const cv::Mat& bgr, const MeshRoi& roi) {
  const cv::Matx23d m = cropToImage(roi);
  // warpAffine's inverse map works on pixel indices: index = continuous - 0.5 on both sides.
  cv::Matx23d inv = m;
  inv(0, 2) += 0.5 * (m(0, 0) + m(0, 1)) - 0.5;
  inv(1, 2) += 0.5 * (m(1, 0) + m(1, 1)) - 0.5;
  cv::Mat colour;
  if (bgr.channels() == 1)
    cv::cvtColor(bgr, colour, cv::COLOR_GRAY2BGR);
  else
    colour = bgr;
  cv::warpAffine(colour, impl_->crop, inv, cv::Size(kCrop, kCrop), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                 cv::BORDER_REPLICATE);
  impl_->blob = cv::dnn::blobFromImage(impl_->crop, 1.0 / 255.0, cv::Size(kCrop, kCrop), cv::Scalar(), true, false);
  impl_->net.setInput(impl_->blob);
  std::vector<cv::Mat> outs;
  impl_->net.forward(outs, std::vector<cv::String>{"Identity", "Identity_1"});
  if (outs.size() != 2 || outs[0].total() != 3 * kMeshPoints || outs[1].total() != 1)
    throw TeacherError("the Face Mesh network gave outputs of an unexpected shape (a different model file?)");
  const float* p = outs[0].ptr<float>();
  MeshResult r;
  r.roi = roi;
  // The crop's pixels to the image's: the depth scales as the plane does.
  const double zScale = std::hypot(m(0, 0), m(1, 0));
  for (int i = 0; i < kMeshPoints; ++i) {
    const double x = p[3 * i], y = p[3 * i + 1], z = p[3 * i + 2];
    r.points[static_cast<size_t>(i)] = {static_cast<float>(m(0, 0) * x + m(0, 1) * y + m(0, 2) - 0.5),
                                        static_cast<float>(m(1, 0) * x + m(1, 1) * y + m(1, 2) - 0.5)};
    r.depth[static_cast<size_t>(i)] = static_cast<float>(z * zScale);
  }
  r.presence = 1.0f / (1.0f + std::exp(-outs[1].ptr<float>()[0]));
  r.next = roiFromPoints(r.points);
  return r;
}

MeshRoi FaceMeshTeacher::roiFromPoints(const MeshLandmarks& p) {
  // The axis-aligned box of the face's points (0-467, not the iris), 1.5 x its larger side,
  // turned to the eye line (outer corners 33 and 263).
  float x0 = p[0].x, x1 = p[0].x, y0 = p[0].y, y1 = p[0].y;
  for (int i = 0; i < kMeshFacePoints; ++i) {
    x0 = std::min(x0, p[static_cast<size_t>(i)].x), x1 = std::max(x1, p[static_cast<size_t>(i)].x);
    y0 = std::min(y0, p[static_cast<size_t>(i)].y), y1 = std::max(y1, p[static_cast<size_t>(i)].y);
  }
  MeshRoi r;
  r.cx = 0.5f * (x0 + x1) + 0.5f;  // continuous coordinates
  r.cy = 0.5f * (y0 + y1) + 0.5f;
  r.side = 1.5f * std::max(x1 - x0, y1 - y0);
  r.angle = std::atan2(p[263].y - p[33].y, p[263].x - p[33].x);
  return r;
}

std::optional<cv::Rect> FaceMeshTeacher::findFace(const cv::Mat& bgr) {
  cv::Mat grey;
  if (bgr.channels() == 1)
    grey = bgr;
  else
    cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  // A face of a fifth of the frame's shorter side or more (the kiosk frames a visitor).
  const int minSide = std::max(24, std::min(grey.cols, grey.rows) / 5);
  for (cv::CascadeClassifier* c : {&impl_->lbp, &impl_->haar}) {
    std::vector<cv::Rect> faces;
    c->detectMultiScale(grey, faces, 1.1, 3, 0, cv::Size(minSide, minSide));
    if (!faces.empty())
      return *std::max_element(faces.begin(), faces.end(),
                               [](const cv::Rect& a, const cv::Rect& b) { return a.area() < b.area(); });
  }
  return std::nullopt;
}

std::optional<MeshResult> FaceMeshTeacher::detect(const cv::Mat& bgr, int passes) {
  const auto box = findFace(bgr);
  if (!box) return std::nullopt;
  MeshRoi roi{static_cast<float>(box->x + 0.5 * box->width), static_cast<float>(box->y + 0.5 * box->height),
              1.5f * static_cast<float>(box->width), 0.0f};
  return track(bgr, roi, std::max(1, passes));
}

MeshResult FaceMeshTeacher::track(const cv::Mat& bgr, const MeshRoi& from, int passes) {
  MeshResult r = run(bgr, from);
  for (int i = 1; i < passes; ++i) r = run(bgr, r.next);
  return r;
}

}  // namespace eriface
