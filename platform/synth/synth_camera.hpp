// The synthetic camera: a seeded person (identity, light, background, noise, motion)
// rendered through the avatar renderer at 320x240, 24 fps, with its known FAPs.
#pragma once

#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "render/avatar_view.hpp"
#include "synth/synth_script.hpp"

namespace eriface {

class SynthCamera {
 public:
  static constexpr int kWidth = 320, kHeight = 240;
  static constexpr double kFps = 24.0;

  struct Frame {
    FapFrame fap;
    std::string label;
    std::array<float, 4> faceBox{};  // x, y, w, h in pixels
    std::array<float, 2> eyeLeft{}, eyeRight{};
  };

  // `frames` is the length of the performance; render(i) wraps around past it.
  SynthCamera(uint32_t seed, int frames);
  // The seed's person, environment and camera performing `script` (e.g. imitationPerformance()).
  SynthCamera(uint32_t seed, std::vector<SynthFrame> script);
  // Renders frame i into `bgr` (8-bit, kWidth x kHeight); returns its truth.
  const Frame& render(int i, cv::Mat& bgr);
  nlohmann::json describe() const;

 private:
  uint32_t seed_;
  AvatarParams identity_;
  std::vector<SynthFrame> script_;
  AvatarView view_;
  cv::Mat background_, avatar_, composite_;
  double noiseSigma_ = 0, blurSigma_ = 0;
  double exposureTarget_ = 0.5, gain_ = 0;  // auto exposure, fixed on the first frame
  Frame current_;
};

}  // namespace eriface
