// Neutral averaging and the fixed-point ERI.
#include "eri/eri.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace eriface {

NeutralAccumulator::NeutralAccumulator(const CanonicalGeometry& g, int patchPixels)
    : g_(g),
      sum_(static_cast<size_t>(g.width * g.height), 0),
      patchSum_(static_cast<size_t>(std::max(patchPixels, 0)), 0) {}

void NeutralAccumulator::reset() {
  std::fill(sum_.begin(), sum_.end(), 0u);
  std::fill(patchSum_.begin(), patchSum_.end(), 0u);
  count_ = 0;
}

void NeutralAccumulator::add(std::span<const uint8_t> aligned, std::span<const uint8_t> patch) {
  for (size_t i = 0; i < sum_.size(); ++i) sum_[i] += aligned[i];
  if (!patchSum_.empty()) {
    if (patch.size() != patchSum_.size())
      throw CalibrationError("calibration: flow patches of " + std::to_string(patch.size()) + " bytes, expected " +
                             std::to_string(patchSum_.size()));
    for (size_t i = 0; i < patchSum_.size(); ++i) patchSum_[i] += patch[i];
  }
  ++count_;
}

void boxAverageQ4(std::span<const uint8_t> in, int w, int h, std::span<uint16_t> out) {
  for (int y = 0; y < h; ++y) {
    const uint8_t* r0 = in.data() + static_cast<size_t>(std::max(y - 1, 0)) * w;
    const uint8_t* r1 = in.data() + static_cast<size_t>(y) * w;
    const uint8_t* r2 = in.data() + static_cast<size_t>(std::min(y + 1, h - 1)) * w;
    uint16_t* o = out.data() + static_cast<size_t>(y) * w;
    for (int x = 0; x < w; ++x) {
      const int xl = std::max(x - 1, 0), xr = std::min(x + 1, w - 1);
      const uint32_t s = r0[xl] + r0[x] + r0[xr] + r1[xl] + r1[x] + r1[xr] + r2[xl] + r2[x] + r2[xr];
      // s * 16 / 9 with 7282 / 4096 = 1.77783 (error 0.003 %), rounded.
      o[x] = static_cast<uint16_t>((s * 7282u + 2048u) >> 12);
    }
  }
}

void finalizeNeutral(NeutralRecord& r, std::span<const uint16_t> mask) {
  const size_t n = r.meanQ8.size();
  r.recipQ20.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const uint32_t d = std::max<uint32_t>(r.meanQ8[i], kNeutralFloorQ8);
    r.recipQ20[i] = static_cast<uint32_t>(((1ull << 28) + d / 2) / d);  // 2^20 / (d / 256)
  }
  double level = 0;
  for (uint16_t i : mask) level += r.meanQ8[i] / 256.0;
  r.meanLevel = mask.empty() ? 0.0f : static_cast<float>(level / static_cast<double>(mask.size()));
}

NeutralRecord NeutralAccumulator::finish(int minFrames, std::span<const uint16_t> mask) const {
  NeutralRecord r;
  r.meanQ8.resize(sum_.size());
  r.recipQ20.resize(sum_.size());
  r.flowReference.resize(patchSum_.size());
  finishInto(minFrames, mask, r);
  return r;
}

void NeutralAccumulator::finishInto(int minFrames, std::span<const uint16_t> mask, NeutralRecord& r) const {
  if (count_ < minFrames)
    throw CalibrationError("calibration: " + std::to_string(count_) + " neutral frames collected, at least " +
                           std::to_string(minFrames) + " are needed");
  const int w = g_.width, h = g_.height;
  r.geometry = g_;
  r.frames = count_;
  r.meanQ8.resize(sum_.size());  // no-ops when the record was sized before
  r.recipQ20.resize(sum_.size());
  r.flowReference.resize(patchSum_.size());
  for (size_t i = 0; i < patchSum_.size(); ++i)
    r.flowReference[i] =
        static_cast<uint8_t>((patchSum_[i] + static_cast<uint32_t>(count_) / 2) / static_cast<uint32_t>(count_));
  // Mean in Q8.8, then the 3x3 box average in Q8.8 (the mean goes through recipQ20 as scratch).
  uint32_t* mean = r.recipQ20.data();
  for (size_t i = 0; i < sum_.size(); ++i)
    mean[i] = static_cast<uint32_t>((static_cast<uint64_t>(sum_[i]) * 256 + static_cast<uint64_t>(count_) / 2) /
                                    static_cast<uint64_t>(count_));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      uint32_t s = 0;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
          s += mean[static_cast<size_t>(std::clamp(y + dy, 0, h - 1) * w + std::clamp(x + dx, 0, w - 1))];
      r.meanQ8[static_cast<size_t>(y * w + x)] = static_cast<uint16_t>((s + 4) / 9);
    }
  finalizeNeutral(r, mask);
}

void computeEri(std::span<const uint8_t> aligned, const NeutralRecord& n, std::span<const uint16_t> mask,
                std::span<uint16_t> smoothQ4, std::span<int16_t> eriQ12) {
  const int w = n.geometry.width, h = n.geometry.height;
  boxAverageQ4(aligned, w, h, smoothQ4);
  for (size_t k = 0; k < mask.size(); ++k) {
    const uint16_t i = mask[k];
    // Q8.4 * (2^20 / neutral) >> 12 = ratio in Q12; < 2^12 * 2^17 fits in 32 bits.
    const uint32_t r = (static_cast<uint32_t>(smoothQ4[i]) * n.recipQ20[i] + 2048u) >> 12;
    eriQ12[k] = static_cast<int16_t>(std::min<uint32_t>(r, kEriMax));
  }
}

void computeEriFloat(std::span<const float> aligned, std::span<const float> neutralMean, const CanonicalGeometry& g,
                     std::span<const uint16_t> mask, std::span<float> eri) {
  const int w = g.width, h = g.height;
  auto box = [&](std::span<const float> img, int x, int y) {
    float s = 0;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx)
        s += img[static_cast<size_t>(std::clamp(y + dy, 0, h - 1) * w + std::clamp(x + dx, 0, w - 1))];
    return s / 9.0f;
  };
  for (size_t k = 0; k < mask.size(); ++k) {
    const int i = mask[k], x = i % w, y = i / w;
    const float num = box(aligned, x, y);
    const float den = std::max(box(neutralMean, x, y), static_cast<float>(kNeutralFloorQ8) / 256.0f);
    eri[k] = std::min(num / den, static_cast<float>(kEriMax) / kEriOne);
  }
}

const char* eriLightName(EriLight l) { return l == EriLight::MedianHalves ? "median-halves" : "none"; }

EriLightNormaliser::EriLightNormaliser(const CanonicalGeometry& g, std::span<const uint16_t> mask) {
  half_.resize(mask.size());
  for (size_t k = 0; k < mask.size(); ++k) {
    half_[k] = static_cast<uint8_t>(2 * (mask[k] % g.width) >= g.width ? 1 : 0);
    ++size_[half_[k]];
  }
  for (auto& h : hist_) h.assign(kEriMax / kBinQ12 + 1, 0u);
}

void EriLightNormaliser::apply(std::span<int16_t> eri) {
  for (auto& h : hist_) std::fill(h.begin(), h.end(), 0u);
  for (size_t k = 0; k < eri.size(); ++k) ++hist_[half_[k]][static_cast<size_t>(eri[k] / kBinQ12)];
  std::array<uint32_t, 2> recipQ12{};
  for (int h = 0; h < 2; ++h) {
    // The bin holding the middle element (the lower middle for an even count).
    const uint32_t want = static_cast<uint32_t>(size_[h] + 1) / 2;
    uint32_t seen = 0;
    size_t b = 0;
    while (b + 1 < hist_[h].size() && seen + hist_[h][b] < want) seen += hist_[h][b++];
    const int m = std::max(static_cast<int>(b) * kBinQ12 + kBinQ12 / 2, kMinMedianQ12);
    last_[h] = m;
    recipQ12[h] = static_cast<uint32_t>(((1u << 24) + static_cast<uint32_t>(m) / 2) / static_cast<uint32_t>(m));
  }
  // eri < 2^15 and recip <= 2^14: the product fits 32 bits.
  for (size_t k = 0; k < eri.size(); ++k) {
    const uint32_t v = (static_cast<uint32_t>(eri[k]) * recipQ12[half_[k]] + 2048u) >> 12;
    eri[k] = static_cast<int16_t>(std::min<uint32_t>(v, kEriMax));
  }
}

void EriLightNormaliser::applyFloat(const CanonicalGeometry& g, std::span<const uint16_t> mask, std::span<float> eri) {
  std::array<std::vector<float>, 2> side;
  for (size_t k = 0; k < mask.size(); ++k) side[2 * (mask[k] % g.width) >= g.width ? 1 : 0].push_back(eri[k]);
  std::array<float, 2> med{};
  for (int h = 0; h < 2; ++h) {
    auto& v = side[static_cast<size_t>(h)];
    const size_t mid = (v.size() + 1) / 2 - 1;
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
    med[static_cast<size_t>(h)] = std::max(v[mid], static_cast<float>(kMinMedianQ12) / kEriOne);
  }
  for (size_t k = 0; k < mask.size(); ++k)
    eri[k] = std::min(eri[k] / med[2 * (mask[k] % g.width) >= g.width ? 1 : 0], static_cast<float>(kEriMax) / kEriOne);
}

}  // namespace eriface
