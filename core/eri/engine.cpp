// Fixed-point inference: the eigen-ERI projection and the RBF SVRs.
#include "eri/engine.hpp"

#include <algorithm>
#include <cmath>

#include "eri/dot.hpp"

namespace eriface {

const std::array<uint32_t, kExpTableSize>& expTable() {
  static const std::array<uint32_t, kExpTableSize> t = [] {
    std::array<uint32_t, kExpTableSize> a{};
    for (int k = 0; k < kExpTableSize; ++k)
      a[static_cast<size_t>(k)] = static_cast<uint32_t>(std::llround(std::exp(-k / 256.0) * 1073741824.0));
    return a;
  }();
  return t;
}

int32_t expQ22(int64_t tQ20) {
  if (tQ20 >= (int64_t{16} << 20)) return 0;
  if (tQ20 < 0) tQ20 = 0;  // never from a valid model (the reader refuses gamma <= 0)
  const auto& exp = expTable();
  const auto idx = static_cast<size_t>(tQ20 >> 12);
  const int64_t frac = tQ20 & 4095;
  const int64_t a = exp[idx], c = exp[idx + 1];
  const int64_t q30 = a + (((c - a) * frac) >> 12);  // c - a <= 0: the arithmetic shift floors
  return static_cast<int32_t>((q30 + 128) >> 8);
}

// ---- inference ----------------------------------------------------------------------------
namespace {

// A FAP's linear weights (|q| <= 2^23): their non-zero span, and each as hi * 2^12 + lo
// with |hi| <= 2^11 and |lo| <= 2^11, so that two int16 dot products (SIMD, dot()'s
// precondition) give the same integer as one int64 sum.
void addLinearWeights(const std::vector<int32_t>& q, std::vector<std::pair<size_t, size_t>>& spans,
                      std::vector<std::vector<int16_t>>& his, std::vector<std::vector<int16_t>>& los) {
  size_t a = 0, e = q.size();
  while (a < e && q[a] == 0) ++a;
  while (e > a && q[e - 1] == 0) --e;
  spans.emplace_back(a, e);
  std::vector<int16_t> hi(e - a), lo(e - a);
  for (size_t i = a; i < e; ++i) {
    const int32_t h = (q[i] + (q[i] >= 0 ? 2048 : -2048)) / 4096;
    hi[i - a] = static_cast<int16_t>(h);
    lo[i - a] = static_cast<int16_t>(q[i] - h * 4096);
  }
  his.push_back(std::move(hi));
  los.push_back(std::move(lo));
}

}  // namespace

EriEngine::EriEngine(const EriModel& m)
    : m_(m),
      features_(static_cast<size_t>(m.basis.count)),
      featuresQ10_(static_cast<size_t>(m.basis.count)),
      centred_(static_cast<size_t>(m.basis.dims)) {
  int maxCount = 0;
  for (const auto& g : m.groups) maxCount = std::max(maxCount, g.count);
  kernel_.resize(static_cast<size_t>(maxCount));
  // |sv|^2 of every support vector (Q20), for the kernel's distance below; the rows padded.
  size_t widest = 0;
  for (const auto& g : m.groups) {
    const auto F = static_cast<size_t>(g.featureCount);
    const size_t Fp = (F + 7) / 8 * 8;
    widest = std::max(widest, Fp);
    std::vector<int64_t> norms(static_cast<size_t>(g.count));
    std::vector<int16_t> rows(static_cast<size_t>(g.count) * Fp, 0);
    for (int s = 0; s < g.count; ++s) {
      const int16_t* sv = g.svQ10.data() + static_cast<size_t>(s) * F;
      norms[static_cast<size_t>(s)] = dot(sv, sv, F);
      std::copy_n(sv, F, rows.begin() + static_cast<std::ptrdiff_t>(static_cast<size_t>(s) * Fp));
    }
    svNorm_.push_back(std::move(norms));
    svPadded_.push_back(std::move(rows));
    padded_.push_back(Fp);
  }
  zq_.assign(widest, 0);
  for (const auto& g : m.groups)
    for (size_t f = 0; f < g.faps.size(); ++f) {
      int twin = -1;
      for (size_t e = 0; e < f && twin < 0; ++e)
        if (g.faps[e].coefQ == g.faps[f].coefQ && g.faps[e].coefScale == g.faps[f].coefScale &&
            g.faps[e].bias == g.faps[f].bias && g.faps[e].linearQ == g.faps[f].linearQ &&
            g.faps[e].linearScale == g.faps[f].linearScale && g.faps[e].linearEriQ == g.faps[f].linearEriQ)
          twin = static_cast<int>(sameAs_.size() - f + e);
      sameAs_.push_back(twin);
      // The linear term's non-zero span (a mouth FAP's weights are zero over the upper
      // face's patch, and the other way round), and of its ERI weights (the eyes' pixels).
      addLinearWeights(g.faps[f].linearQ, linearSpan_, linearHi_, linearLo_);
      addLinearWeights(g.faps[f].linearEriQ, linearEriSpan_, linearEriHi_, linearEriLo_);
      eriLessOne_.resize(std::max(eriLessOne_.size(), linearEriHi_.back().size()));
    }
  // A region's basis vectors are zero outside it: the dot products only need the span
  // between the first and the last non-zero entry (the upper face's vectors stop half-way
  // down the mask, the flow's start after it).
  const size_t P = static_cast<size_t>(m.basis.dims);
  for (int j = 0; j < m.basis.count; ++j) {
    const int16_t* row = m.basis.basisQ14.data() + static_cast<size_t>(j) * P;
    size_t a = 0, e = P;
    while (a < P && row[a] == 0) ++a;
    while (e > a && row[e - 1] == 0) --e;
    rowBegin_.push_back(static_cast<int>(a));
    rowEnd_.push_back(static_cast<int>(e));
  }
}

void EriEngine::project(std::span<const int16_t> in, std::span<int16_t> z) {
  const auto& b = m_.basis;
  const size_t P = static_cast<size_t>(b.dims);
  // Centre once: |eri - psi| <= 2^14 (both in [0, 4] as Q12) fits int16, and so does
  // |flow - psi| (both within +-12 patch pixels as Q9: < 12289).
  int16_t* d = centred_.data();
  for (size_t i = 0; i < P; ++i) d[i] = static_cast<int16_t>(in[i] - b.psiQ12[i]);
  for (int j = 0; j < b.count; ++j) {
    const auto a = static_cast<size_t>(rowBegin_[static_cast<size_t>(j)]);
    const auto e = static_cast<size_t>(rowEnd_[static_cast<size_t>(j)]);
    const int16_t* row = b.basisQ14.data() + static_cast<size_t>(j) * P;
    // |d| <= 2^14 and |basis| < 2^14: the preconditions of dot().
    const int64_t acc = dot(d + a, row + a, e - a);
    // Rounded arithmetic shift (>> of a negative value is arithmetic in C++20).
    const int64_t shifted = (acc + (int64_t{1} << 15)) >> 16;
    const int64_t v = b.toFeature[static_cast<size_t>(j)].apply(shifted);
    z[static_cast<size_t>(j)] = static_cast<int16_t>(std::clamp<int64_t>(v, -32767, 32767));
  }
}

void EriEngine::predict(std::span<const int16_t> z, std::span<float> faps) {
  const size_t J = static_cast<size_t>(m_.basis.count);
  // Features to Q10 (|q| <= 2^13): products with a support vector (< 2^26) sum in blocks
  // of 8 within int32.
  int16_t* zq = featuresQ10_.data();
  for (size_t j = 0; j < J; ++j) zq[j] = static_cast<int16_t>((z[j] + 2) >> 2);
  size_t out = 0;
  for (size_t gi = 0; gi < m_.groups.size(); ++gi) {
    const SvrGroup& g = m_.groups[gi];
    // Kernel values shared by every FAP of the group.
    const size_t F = static_cast<size_t>(g.featureCount), Fp = padded_[gi];
    int16_t* zg = zq_.data();
    std::copy_n(zq + g.featureBegin, F, zg);
    std::fill(zg + F, zg + Fp, int16_t{0});
    // |z - sv|^2 = |z|^2 + |sv|^2 - 2 z.sv, exactly in integers (the same d2 as summing the
    // squared differences, in one pass over each support vector instead of two; |z|, |sv|
    // <= 2^13 in Q10, both clamp at +-8: the preconditions of dot()). The zeros of the
    // padding add nothing.
    const int64_t zz = dot(zg, zg, F);
    const int64_t* norms = svNorm_[gi].data();
    const int16_t* rows = svPadded_[gi].data();
    for (int s = 0; s < g.count; ++s) {
      const int16_t* sv = rows + static_cast<size_t>(s) * Fp;
      const int64_t d2 = zz + norms[s] - 2 * dot(zg, sv, Fp);  // Q20
      // gamma * d^2 in Q20. The requantiser's multiplier is < 2^31, so d2 must stay below
      // 2^32 for the product to fit 64 bits; a larger d2 (a face far from every support
      // vector) loses its 8 low bits first, which a kernel argument that large never misses.
      const int64_t t = d2 < (int64_t{1} << 32) ? g.gammaQ.apply(d2) : g.gammaQ.apply(d2 >> 8) << 8;
      kernel_[static_cast<size_t>(s)] = expQ22(t);
    }
    for (const SvrFap& f : g.faps) {
      if (sameAs_[out] >= 0) {  // a twin: the same coefficients, the same value
        faps[out] = faps[static_cast<size_t>(sameAs_[out])];
        ++out;
        continue;
      }
      int64_t acc = 0;
      for (int s = 0; s < g.count; ++s)
        acc += static_cast<int64_t>(f.coefQ[static_cast<size_t>(s)]) * kernel_[static_cast<size_t>(s)];
      faps[out++] = static_cast<float>(static_cast<double>(acc) * f.coefScale / 4194304.0) + f.bias;  // kernel Q22
    }
  }
}

void EriEngine::addLinear(std::span<const int16_t> inputQ, std::span<float> faps) {
  const size_t E = m_.mask.size();
  size_t out = 0;
  for (const SvrGroup& g : m_.groups)
    for (const SvrFap& f : g.faps) {
      if (f.hasLinear() && sameAs_[out] < 0) {
        // Flow features (Q9, |x| <= 6144, the input's precondition as for the projection)
        // times weights (|q| <= 2^23): |sum| < 2^50, exactly as sum q x.
        const int16_t* x = inputQ.data() + E + linearSpan_[out].first;
        const size_t n = linearHi_[out].size();
        const int64_t lin = dot(linearHi_[out].data(), x, n) * 4096 + dot(linearLo_[out].data(), x, n);
        double value = static_cast<double>(lin) / kFlowOne;
        // ERI pixels: the ratio less 1 (Q12; the ERI is within [0, 4], clamped here again so
        // that |x| < 2^14, dot()'s precondition, whatever the input) times weights (|q| <=
        // 2^23) over at most 2^20 pixels (the model's check).
        if (const size_t ne = linearEriHi_[out].size(); ne > 0) {
          const int16_t* r = inputQ.data() + linearEriSpan_[out].first;
          for (size_t i = 0; i < ne; ++i)
            eriLessOne_[i] = static_cast<int16_t>(std::clamp<int>(r[i], 0, 4 * 4096) - 4096);
          const int64_t le = dot(linearEriHi_[out].data(), eriLessOne_.data(), ne) * 4096 +
                             dot(linearEriLo_[out].data(), eriLessOne_.data(), ne);
          value += static_cast<double>(le) / 4096.0;
        }
        faps[out] += static_cast<float>(value * f.linearScale);
      } else if (sameAs_[out] >= 0) {
        faps[out] = faps[static_cast<size_t>(sameAs_[out])];
      }
      ++out;
    }
}

void EriEngine::estimate(std::span<const int16_t> eriQ12, std::span<float> faps) {
  project(eriQ12, features_);
  predict(features_, faps);
  addLinear(eriQ12, faps);
}

void addLinearFloat(const EriModel& m, std::span<const float> in, std::span<float> faps) {
  const size_t E = m.mask.size();
  size_t out = 0;
  for (const SvrGroup& g : m.groups)
    for (const SvrFap& f : g.faps) {
      double lin = 0;
      for (size_t i = 0; i < f.linearQ.size(); ++i)
        lin += f.linearQ[i] * static_cast<double>(f.linearScale) *
               std::clamp(static_cast<double>(in[E + i]), -double{kFlowClamp}, double{kFlowClamp});
      for (size_t i = 0; i < f.linearEriQ.size(); ++i)
        lin += f.linearEriQ[i] * static_cast<double>(f.linearScale) *
               (std::clamp(static_cast<double>(in[i]), 0.0, 4.0) - 1.0);
      faps[out++] += static_cast<float>(lin);
    }
}

void projectFloat(const EriModel& m, std::span<const float> in, std::span<float> z) {
  const auto& b = m.basis;
  const size_t P = static_cast<size_t>(b.dims), E = m.mask.size();
  for (int j = 0; j < b.count; ++j) {
    double acc = 0;
    for (size_t i = 0; i < P; ++i)
      acc += (in[i] - b.psiQ12[i] / (i < E ? 4096.0 : double{kFlowOne})) *
             (b.basisQ14[static_cast<size_t>(j) * P + i] * static_cast<double>(b.basisScale[static_cast<size_t>(j)]));
    z[static_cast<size_t>(j)] = static_cast<float>(acc / b.sigma[static_cast<size_t>(j)]);
  }
}

void predictFloat(const EriModel& m, std::span<const float> z, std::span<float> faps) {
  size_t out = 0;
  std::vector<double> k;
  for (const SvrGroup& g : m.groups) {
    k.assign(static_cast<size_t>(g.count), 0.0);
    const size_t F = static_cast<size_t>(g.featureCount);
    for (int s = 0; s < g.count; ++s) {
      double d2 = 0;
      for (size_t j = 0; j < F; ++j) {
        const double d = z[static_cast<size_t>(g.featureBegin) + j] - g.svQ10[static_cast<size_t>(s) * F + j] / 1024.0;
        d2 += d * d;
      }
      k[static_cast<size_t>(s)] = std::exp(-g.gamma * d2);
    }
    for (const SvrFap& f : g.faps) {
      double acc = 0;
      for (int s = 0; s < g.count; ++s)
        acc += f.coefQ[static_cast<size_t>(s)] * static_cast<double>(f.coefScale) * k[static_cast<size_t>(s)];
      faps[out++] = static_cast<float>(acc + f.bias);
    }
  }
}

const std::vector<int>& defaultEngineFaps() {
  static const std::vector<int> f = {3, 4, 5, 6, 7, 12, 13, 19, 20, 21, 22, 31, 32, 33, 34, 35, 36, 37, 38, 41, 42};
  return f;
}

const std::vector<int>& enginePoseFaps() {
  static const std::vector<int> f = {48, 49};
  return f;
}

}  // namespace eriface
