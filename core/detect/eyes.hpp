// Eye centres inside a detected face box, by means of gradients (Timm & Barth, VISAPP 2011):
// the centre of a dark round iris is the point that most image gradients point away from.
// Each eye is searched in a window placed by where the face cascade puts eyes in its box;
// the window is resampled to a fixed grid, so the cost and memory do not depend on the
// face's size. Float arithmetic: this is alignment, not the ERI/PCA/SVR inference path.
#pragma once

#include <array>
#include <cstdint>

#include "detect/lbp_detector.hpp"
#include "util/geometry.hpp"

namespace eriface {

struct EyeLayout {
  // Eye centres as fractions of the cascade's box (lbpcascade_frontalface_improved):
  // measured on detections of synthetic people against their known eye centres, and
  // consistent with photographs; the search window is wide enough for either.
  float leftX = 0.81f, rightX = 0.19f, y = 0.295f;
  float windowWidth = 0.34f, windowHeight = 0.22f;  // fractions of the box side
};

struct EyeEstimate {
  EyePair eyes;
  float leftScore = 0, rightScore = 0;  // objective at the optimum (0-1; higher = clearer)
};

class EyeLocator {
 public:
  static constexpr int kGridW = 32, kGridH = 24;
  static_assert(kGridW % 4 == 0, "the objective runs over rows in vectors of 4");
  explicit EyeLocator(const EyeLayout& layout = {});
  // No allocation.
  EyeEstimate locate(const GreyView& frame, const Box& face);

 private:
  // One eye: searches the window centred at (cx, cy) of size w x h; returns the centre in
  // frame pixels and the objective there.
  std::array<float, 3> one(const GreyView& frame, float cx, float cy, float w, float h);

  void unitTable(float sx, float sy);

  EyeLayout layout_;
  std::array<float, kGridW * kGridH> grey_{}, gx_{}, gy_{}, weight_{}, score_{}, acc_{}, prior_{};
  static constexpr size_t kTable = (2 * kGridW - 1) * (2 * kGridH - 1);
  std::array<float, kTable> unitX_{}, unitY_{};
  float tableAspect_ = -1;
  std::array<int, kGridW * kGridH> strong_{};
};

}  // namespace eriface
