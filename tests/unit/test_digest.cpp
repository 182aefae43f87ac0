// The fixed-point inference gives the same bits on every architecture (x86_64, arm64,
// armhf): a digest of every stage's output on fixed inputs, against one committed value.
// The inputs are made with integer arithmetic only (no libm), so they are the same bytes
// everywhere; the model is the default one.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>

#include "eri/engine.hpp"
#include "eri/eri.hpp"
#include "eri/frame_input.hpp"
#include "util/rng.hpp"

using namespace eriface;

namespace {

// A face-like frame: background gradient, a bright oval, dark eyes, brows and a mouth that
// opens with `open` (0..5), noise from the portable generator.
std::vector<uint8_t> frame(uint32_t seed, int open, int shift) {
  constexpr int w = 320, h = 240;
  Rng r(seed);
  std::vector<uint8_t> img(static_cast<size_t>(w * h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int dx = x - 160 - shift, dy = y - 115;
      int v = 60 + x / 8 + y / 6;
      if (dx * dx * 100 / (55 * 55) + dy * dy * 100 / (72 * 72) < 100) v = 165 - (dx * dx + dy * dy) / 120;
      for (int ex : {130 + shift, 190 + shift}) {
        const int ddx = x - ex, ddy = y - 95;
        if (ddx * ddx + ddy * ddy < 49) v = 35;
        if (ddy >= -16 && ddy <= -12 && ddx * ddx < 225) v = 70 - open * 3;
      }
      const int mx = x - 160 - shift, my = y - 150;
      if (mx * mx < 22 * 22 && my >= -2 - open && my <= 2 + 2 * open) v = 45;
      v += static_cast<int>(r.next() & 7u) - 3;
      img[static_cast<size_t>(y * w + x)] = static_cast<uint8_t>(v < 0 ? 0 : v > 255 ? 255 : v);
    }
  return img;
}

struct Fnv {
  uint64_t h = 1469598103934665603ull;
  void add(const void* p, size_t n) {
    const auto* b = static_cast<const uint8_t*>(p);
    for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  }
};

}  // namespace

TEST(Digest, FixedPointInferenceIsBitIdenticalAcrossArchitectures) {
  const EriModel model = readModelFile(ERIFACE_DEFAULT_MODEL);
  const CanonicalGeometry& g = model.geometry;
  EriEngine engine(model);
  FrameInput input(model);
  NeutralAccumulator acc(g, input.patchPixels());
  const auto eyesAt = [](int shift, int k) {
    // Quarter-pixel offsets: exact in float.
    const float o = static_cast<float>(k % 5) * 0.25f;
    return EyePair{190.0f + static_cast<float>(shift) + o, 95.0f - o, 130.0f + static_cast<float>(shift) + o, 95.0f};
  };
  for (int k = 0; k < 8; ++k) {
    const std::vector<uint8_t> f = frame(100 + static_cast<uint32_t>(k), 0, 0);
    input.warp({f.data(), 320, 240, 320}, similarityFor(g, eyesAt(0, 0)));
    acc.add(input.canonical(), input.patch());
  }
  const NeutralRecord neutral = acc.finish(8, model.mask);
  input.setNeutral(neutral);
  std::vector<int16_t> eri(model.inputSize()), features(static_cast<size_t>(model.basis.count));
  std::vector<float> faps(model.faps().size());
  Fnv all;
  all.add(neutral.meanQ8.data(), neutral.meanQ8.size() * 2);
  all.add(neutral.recipQ20.data(), neutral.recipQ20.size() * 4);
  all.add(neutral.flowReference.data(), neutral.flowReference.size());
  for (int k = 0; k < 24; ++k) {
    const int shift = k % 3 - 1;
    const std::vector<uint8_t> f = frame(500 + static_cast<uint32_t>(k), k % 6, shift);
    // The flow (both patches) is float arithmetic: with -ffp-contract=off and no reassociation it
    // rounds the same on every target, and so its Q9 features go into the digest too.
    input.compute({f.data(), 320, 240, 320}, similarityFor(g, eyesAt(shift, k)), eri);
    engine.project(eri, features);
    engine.predict(features, faps);
    engine.addLinear(eri, faps);  // the flow's linear terms
    all.add(input.canonical().data(), input.canonical().size());
    all.add(eri.data(), eri.size() * 2);
    all.add(features.data(), features.size() * 2);
    for (float v : faps) {
      uint32_t bits;
      std::memcpy(&bits, &v, 4);
      all.add(&bits, 4);
    }
  }
  // Measured on x86_64 (SSE2), and the same on arm64 (NEON) and armhf (scalar) under qemu.
  // A change of the model, the kernels or their rounding changes it: look at why first.
  constexpr uint64_t kDigest = 0x7f061828366ec156ull;
  char hex[32];
  std::snprintf(hex, sizeof hex, "0x%016llxull", static_cast<unsigned long long>(all.h));
  EXPECT_EQ(all.h, kDigest) << "digest " << hex;
}
