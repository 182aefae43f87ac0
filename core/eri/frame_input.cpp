// The engine's input from one camera frame (see frame_input.hpp).
#include "eri/frame_input.hpp"

#include <string>

namespace eriface {

FrameInput::FrameInput(const CanonicalGeometry& g, std::span<const uint16_t> mask, const FlowPatch* flow)
    : g_(g), mask_(mask), canon_(static_cast<size_t>(g.width * g.height)), smooth_(canon_.size()) {
  if (flow) {
    patch_ = *flow;
    flowDims_ = static_cast<size_t>(flow->dims());
    patchImg_.resize(static_cast<size_t>(flow->width * flow->height));
    flowXY_.resize(2 * patchImg_.size());
    flow_.emplace(*flow);
  }
}

void FrameInput::warp(const GreyView& frame, const Affine& where) {
  warpToCanonical(frame, where, g_, canon_);
  if (hasFlow()) {
    CanonicalGeometry pg;  // the warp only needs the output size
    pg.width = patch_.width;
    pg.height = patch_.height;
    warpToCanonical(frame, patch_.toCamera(where), pg, patchImg_);
  }
}

void FrameInput::setNeutral(const NeutralRecord& n) {
  if (n.meanQ8.size() != canon_.size())
    throw CalibrationError("calibration: a neutral face of " + std::to_string(n.meanQ8.size()) +
                           " pixels, the model's canonical face has " + std::to_string(canon_.size()));
  if (hasFlow()) {
    if (n.flowReference.size() != patchImg_.size())
      throw CalibrationError("calibration: the model measures the mouth's flow, but the neutral record has " +
                             (n.flowReference.empty()
                                  ? std::string("no mouth patch")
                                  : std::to_string(n.flowReference.size()) + " patch bytes, expected " +
                                        std::to_string(patchImg_.size())) +
                             ": calibrate again");
    flow_->setReference(n.flowReference);
  }
  neutral_ = &n;
}

void FrameInput::computeWarped(std::span<int16_t> out) {
  if (!neutral_) throw CalibrationError("calibration: no neutral face set before the first frame");
  computeEri(canon_, *neutral_, mask_, smooth_, out.first(mask_.size()));
  if (hasFlow()) {
    flow_->compute(patchImg_, flowXY_);
    flowFeatures(patch_, flowXY_, out.subspan(mask_.size(), flowDims_));
  }
}

}  // namespace eriface
