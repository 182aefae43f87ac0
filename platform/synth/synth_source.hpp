// "synth:seed=N" as a live camera: the synthetic person's performance is rendered once at
// start-up (each frame costs ~40 ms on llvmpipe, too slow to render live next to the
// avatar on a small machine), then delivered at 24 frames per second like a camera that
// does not wait for anyone. The known FAPs of each frame stay available for accuracy.
#pragma once

#include <functional>

#include "fap/fap_frame.hpp"
#include "source/frame_source.hpp"
#include "synth/synth_script.hpp"

namespace eriface {

class SynthSource final : public FrameSource {
 public:
  // progress(i, n) is called while rendering.
  SynthSource(uint32_t seed, int frames, const std::function<void(int, int)>& progress = {});
  // The seed's person performing `script` (e.g. imitationPerformance()).
  SynthSource(uint32_t seed, std::vector<SynthFrame> script, const std::function<void(int, int)>& progress = {});
  int width() const override;
  int height() const override;
  double fps() const override;
  std::string describe() const override;
  ReadStatus read(GreyFrame& out) override;
  const FapFrame* truth(int index) const override { return &truth_[static_cast<size_t>(index) % truth_.size()]; }
  int length() const { return static_cast<int>(frames_.size()); }

 private:
  uint32_t seed_;
  std::vector<std::vector<uint8_t>> frames_;
  std::vector<FapFrame> truth_;
  int64_t start_ = 0;
  uint64_t n_ = 0;
};

}  // namespace eriface
