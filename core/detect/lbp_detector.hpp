// A multi-scale LBP cascade face detector in fixed memory and integer arithmetic.
//
// It evaluates the cascades OpenCV trains (for example lbpcascade_frontalface_improved.xml,
// 45x45 windows) and reproduces cv::CascadeClassifier::detectMultiScale decision for
// decision: the same scale ladder, the same bit-exact bilinear down-scaling
// (INTER_LINEAR_EXACT: 8-bit coefficients, 16-bit rows, rounded), the same window
// stepping (2 px below scale 2, 1 px above, one extra step after a first-stage
// rejection) and the same grouping (eps 0.2, minNeighbors, nested-box filter). Stage sums
// are integers: each leaf value is quantised to Q24 (the cascade's stage thresholds have a
// 1e-5 margin, far above the 3e-8 per leaf this costs).
//
// Why not call OpenCV on the device? detectMultiScale allocates its pyramid, candidate
// vectors and grouping labels on every call and spreads the scan over a thread pool;
// here all buffers are sized once for the camera frame, and a tracking mode scans only
// near the last face at nearby scales.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "util/geometry.hpp"

namespace eriface {

// A cascade as flat arrays (the platform parses the XML once and hands these over).
struct LbpCascade {
  int windowWidth = 0, windowHeight = 0;
  struct Stage {
    int firstWeak = 0, weakCount = 0;
    float threshold = 0;  // as in the file; OpenCV compares against threshold - 1e-5
  };
  struct Weak {
    int feature = 0;
    std::array<int32_t, 8> subset{};  // 256-bit category set: bit c -> left leaf
    float left = 0, right = 0;
  };
  struct Rect {
    int x = 0, y = 0, width = 0, height = 0;  // one cell of the 3x3 LBP grid
  };
  std::vector<Stage> stages;
  std::vector<Weak> weaks;
  std::vector<Rect> features;
};

class CascadeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Checks structure (indices in range, cells inside the window); throws CascadeError.
void validateCascade(const LbpCascade& c);

struct Box {
  int x = 0, y = 0, width = 0, height = 0;
};
float iou(const Box& a, const Box& b);
Box clipToFrame(const Box& b, int frameWidth, int frameHeight);

struct Detection {
  Box box;
  int neighbors = 0;  // raw windows in its group: the detector's confidence
};

struct DetectParams {
  double scaleFactor = 1.1;
  int minNeighbors = 3;
  int minWidth = 0, minHeight = 0;  // 0: the cascade window
  int maxWidth = 0, maxHeight = 0;  // 0: the frame
};

class LbpDetector {
 public:
  static constexpr int kMaxCandidates = 4096;
  static constexpr int kMaxDetections = 64;
  static constexpr int kMaxScales = 64;

  // Sizes every buffer for frames of frameWidth x frameHeight.
  LbpDetector(const LbpCascade& cascade, int frameWidth, int frameHeight, const DetectParams& params = {});

  // Full search of the frame (which must have the size given at construction).
  std::span<const Detection> detect(const GreyView& frame);
  // Tracking search: windows whose box lies inside `roi` (frame pixels) at the scales whose
  // window side is within [minSide, maxSide], grouped with the given minNeighbors.
  std::span<const Detection> detectIn(const GreyView& frame, const Box& roi, int minNeighbors, int minSide,
                                      int maxSide);

  // The raw accepted windows of the last call, before grouping and clipping (for tests).
  std::span<const Box> candidates() const { return {candidates_.data(), static_cast<size_t>(candidateCount_)}; }
  bool candidatesOverflowed() const { return overflow_; }
  int frameWidth() const { return frameW_; }
  int frameHeight() const { return frameH_; }
  // Window evaluations in the last call (what tracking saves).
  long windowsEvaluated() const { return windows_; }

 private:
  struct Scale {
    float factor = 1;
    int width = 0, height = 0;  // scaled image
    int step = 2;
    int windowW = 0, windowH = 0;
    int xTab = 0, yTab = 0;  // offsets into the coefficient tables
  };
  struct WeakQ {
    int feature;
    std::array<uint32_t, 8> subset;
    int32_t left, right;
  };
  struct StageQ {
    int first, count;
    int32_t threshold;
  };

  void scanScale(const GreyView& frame, const Scale& s, int x0, int y0, int x1, int y1);
  void resizeRegion(const GreyView& frame, const Scale& s, int x0, int y0, int x1, int y1);
  void integralRegion(int w, int h);
  int evaluate(const uint32_t* window) const;
  std::span<const Detection> group(int minNeighbors);

  int frameW_, frameH_;
  DetectParams params_;
  int winW_, winH_;
  std::vector<StageQ> stages_;
  std::vector<WeakQ> weaks_;
  std::vector<std::array<int, 16>> featureOffsets_;  // integral-image offsets, stride iStride_
  std::vector<Scale> scales_;
  // INTER_LINEAR_EXACT tables per scale: source index and Q8 weight of the second tap;
  // weight -1 marks a border sample (the edge pixel repeated).
  std::vector<int32_t> xIndex_, yIndex_;
  std::vector<int16_t> xWeight_, yWeight_;
  std::vector<uint16_t> rowA_, rowB_;  // horizontally interpolated rows, Q8
  std::vector<uint8_t> scaled_;        // stride frameW_
  std::vector<uint32_t> integral_;     // stride iStride_ (wraps: cell sums stay exact)
  int iStride_;
  // Candidates and grouping scratch, sized kMaxCandidates at construction.
  std::vector<Box> candidates_;
  int candidateCount_ = 0;
  bool overflow_ = false;
  long windows_ = 0;
  std::vector<int> parent_, label_, counts_;
  std::vector<int64_t> sums_;
  std::vector<Box> means_;
  std::array<Detection, kMaxDetections> detections_{};
  int detectionCount_ = 0;
};

}  // namespace eriface
