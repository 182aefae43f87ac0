// The engine's input from one camera frame (see frame_input.hpp).
#include "eri/frame_input.hpp"

#include <string>

namespace eriface {

FrameInput::FrameInput(const CanonicalGeometry& g, std::span<const uint16_t> mask, std::span<const FlowPatch> flows,
                       EriLight light)
    : g_(g),
      mask_(mask),
      patches_(flows.begin(), flows.end()),
      canon_(static_cast<size_t>(g.width * g.height)),
      smooth_(canon_.size()) {
  size_t pixels = 0;
  for (const FlowPatch& p : patches_) {
    patchAt_.push_back(pixels);
    featureAt_.push_back(flowDims_);
    pixels += static_cast<size_t>(p.width) * static_cast<size_t>(p.height);
    flowDims_ += static_cast<size_t>(p.dims());
    flows_.emplace_back(p);
  }
  patchImg_.resize(pixels);
  canonDepth_ = depthGridQ4(g);
  for (const FlowPatch& p : patches_) {
    const std::vector<int16_t> d = depthGridQ4(g, p.u0, p.v0, p.step, p.width, p.height);
    patchDepth_.insert(patchDepth_.end(), d.begin(), d.end());
  }
  if (light == EriLight::MedianHalves) light_.emplace(g, mask);
  flowXY_.resize(2 * pixels);
}

void FrameInput::warp(const GreyView& frame, const Affine& where) {
  warpToCanonical(frame, where, g_, canon_, -1, canonDepth_);
  for (size_t k = 0; k < patches_.size(); ++k) {
    CanonicalGeometry pg;  // the warp only needs the output size
    pg.width = patches_[k].width;
    pg.height = patches_[k].height;
    warpToCanonical(frame, patches_[k].toCamera(where), pg,
                    std::span<uint8_t>(patchImg_).subspan(patchAt_[k], patchSize(k)), -1,
                    std::span<const int16_t>(patchDepth_).subspan(patchAt_[k], patchSize(k)));
  }
}

void FrameInput::setNeutral(const NeutralRecord& n) {
  if (n.meanQ8.size() != canon_.size())
    throw CalibrationError("calibration: a neutral face of " + std::to_string(n.meanQ8.size()) +
                           " pixels, the model's canonical face has " + std::to_string(canon_.size()));
  if (hasFlow()) {
    if (n.flowReference.size() != patchImg_.size())
      throw CalibrationError("calibration: the model measures the face's flow, but the neutral record has " +
                             (n.flowReference.empty()
                                  ? std::string("no flow patches")
                                  : std::to_string(n.flowReference.size()) + " patch bytes, expected " +
                                        std::to_string(patchImg_.size())) +
                             ": calibrate again");
    for (size_t k = 0; k < patches_.size(); ++k)
      flows_[k].setReference(std::span<const uint8_t>(n.flowReference).subspan(patchAt_[k], patchSize(k)));
  }
  neutral_ = &n;
}

void FrameInput::computeWarped(std::span<int16_t> out) {
  if (!neutral_) throw CalibrationError("calibration: no neutral face set before the first frame");
  computeEri(canon_, *neutral_, mask_, smooth_, out.first(mask_.size()));
  if (light_) light_->apply(out.first(mask_.size()));
  for (size_t k = 0; k < patches_.size(); ++k) {
    const std::span<float> xy = std::span<float>(flowXY_).subspan(2 * patchAt_[k], 2 * patchSize(k));
    flows_[k].compute(std::span<const uint8_t>(patchImg_).subspan(patchAt_[k], patchSize(k)), xy);
    flowFeatures(patches_[k], xy, out.subspan(mask_.size() + featureAt_[k], static_cast<size_t>(patches_[k].dims())));
  }
}

}  // namespace eriface
