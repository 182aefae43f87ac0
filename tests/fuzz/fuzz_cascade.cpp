// libFuzzer: a cascade as the platform hands it to the detector (the flat arrays parsed
// from an XML file that may be anyone's), made from the bytes: window, stages, weak
// classifiers with their leaves and category sets, cells — then a frame of the bytes'
// size and pixels. What validateCascade accepts must then build a detector and scan the
// frame, fully and in tracking mode, within its memory and without undefined behaviour.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "detect/lbp_detector.hpp"
#include "fuzz_bytes.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace eriface;
  fuzz::Bytes b{data, size};
  LbpCascade c;
  c.windowWidth = b.u8() % 40;
  c.windowHeight = b.u8() % 40;
  const int stages = b.u8() % 6, features = b.u8() % 12;
  int first = 0;
  for (int s = 0; s < stages; ++s) {
    LbpCascade::Stage st;
    st.firstWeak = (b.u8() & 7) == 0 ? b.i8() : first;  // mostly in order, sometimes not
    st.weakCount = b.u8() % 5;
    st.threshold = (b.u8() & 3) == 0 ? b.f32() : static_cast<float>(b.i8()) / 16.0f;
    first += st.weakCount;
    c.stages.push_back(st);
  }
  for (int w = 0; w < first; ++w) {
    LbpCascade::Weak k;
    k.feature = (b.u8() & 7) == 0 ? b.i8() : b.u8() % (features + 1);
    for (auto& s : k.subset) s = b.i32();
    const bool raw = (b.u8() & 3) == 0;
    k.left = raw ? b.f32() : static_cast<float>(b.i8()) / 32.0f;
    k.right = raw ? b.f32() : static_cast<float>(b.i8()) / 32.0f;
    c.weaks.push_back(k);
  }
  for (int f = 0; f < features; ++f) c.features.push_back({b.i8() % 16, b.i8() % 16, b.i8() % 16, b.i8() % 16});
  const int w = 1 + b.u8() % 96, h = 1 + b.u8() % 96;
  DetectParams params;
  params.scaleFactor = 1.05 + (b.u8() % 64) / 16.0;
  params.minNeighbors = b.u8() % 4;
  std::vector<uint8_t> pixels(static_cast<size_t>(w) * static_cast<size_t>(h));
  for (size_t i = 0; i < pixels.size(); ++i) pixels[i] = b.n > 0 ? b.u8() : static_cast<uint8_t>(i * 37);
  try {
    LbpDetector d(c, w, h, params);
    const GreyView frame{pixels.data(), w, h, w};
    (void)d.detect(frame);
    const Box roi{b.i8(), b.i8(), b.u8(), b.u8()};
    const int minSide = b.u8(), maxSide = b.u8();
    (void)d.detectIn(frame, roi, params.minNeighbors, minSide, maxSide);
  } catch (const CascadeError&) {
  }
  return 0;
}
