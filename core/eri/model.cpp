// .erim reading/writing (little-endian, CRC-32 at the end) and fixed-point inference.
#include "eri/model.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <istream>
#include <iterator>
#include <ostream>

#include "eri/dot.hpp"
#include "util/crc32.hpp"

namespace eriface {

Requant Requant::of(double m) {
  Requant r;
  if (m == 0) return r;
  int e = 0;
  const double f = std::frexp(m, &e);  // m = f * 2^e, |f| in [0.5, 1)
  int64_t q = std::llround(f * (1ll << 31));
  if (q == (1ll << 31)) {
    q /= 2;
    ++e;
  }
  r.mult = static_cast<int32_t>(q);
  r.shift = 31 - e;
  return r;
}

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
  const auto& exp = expTable();
  const auto idx = static_cast<size_t>(tQ20 >> 12);
  const int64_t frac = tQ20 & 4095;
  const int64_t a = exp[idx], c = exp[idx + 1];
  const int64_t q30 = a + (((c - a) * frac) >> 12);  // c - a <= 0: the arithmetic shift floors
  return static_cast<int32_t>((q30 + 128) >> 8);
}

std::vector<int> EriModel::faps() const {
  std::vector<int> out;
  for (const auto& g : groups)
    for (const auto& f : g.faps) out.push_back(f.fap);
  return out;
}

size_t EriModel::totalSupportVectors() const {
  size_t n = 0;
  for (const auto& g : groups) n += static_cast<size_t>(g.count);
  return n;
}

// ---- file format --------------------------------------------------------------------------
namespace {

constexpr char kMagic[4] = {'E', 'R', 'I', 'M'};

struct Out {
  std::string buf;
  template <class T>
  void put(T v) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));  // the targets (x86_64, arm64, armhf) are little-endian
    buf.append(b, sizeof(T));
  }
  template <class T>
  void vec(const std::vector<T>& v) {
    put<uint32_t>(static_cast<uint32_t>(v.size()));
    if (!v.empty()) buf.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
  void str(const std::string& s) {
    put<uint32_t>(static_cast<uint32_t>(s.size()));
    buf.append(s);
  }
};

struct In {
  const std::string& buf;
  size_t pos;
  const std::string& source;
  [[noreturn]] void fail(const std::string& what) const {
    throw ModelError(source + ": " + what + " (at byte " + std::to_string(pos) +
                     "); the model file is corrupt or truncated: retrain it or copy it again");
  }
  template <class T>
  T get() {
    if (pos + sizeof(T) > buf.size()) fail("unexpected end of file");
    T v;
    std::memcpy(&v, buf.data() + pos, sizeof(T));
    pos += sizeof(T);
    return v;
  }
  template <class T>
  std::vector<T> vec(size_t expect, const char* what) {
    const uint32_t n = get<uint32_t>();
    if (expect != SIZE_MAX && n != expect)
      fail(std::string(what) + ": " + std::to_string(n) + " entries, expected " + std::to_string(expect));
    if (pos + static_cast<size_t>(n) * sizeof(T) > buf.size()) fail(std::string(what) + ": unexpected end of file");
    std::vector<T> v(n);
    if (n > 0) std::memcpy(v.data(), buf.data() + pos, n * sizeof(T));
    pos += n * sizeof(T);
    return v;
  }
  std::string str() {
    const uint32_t n = get<uint32_t>();
    if (pos + n > buf.size()) fail("unexpected end of file in a string");
    std::string s = buf.substr(pos, n);
    pos += n;
    return s;
  }
};

}  // namespace

void writeModel(std::ostream& os, const EriModel& m) {
  Out o;
  o.buf.append(kMagic, 4);
  o.put<uint32_t>(EriModel::kVersion);
  const auto& g = m.geometry;
  o.put<int32_t>(g.width);
  o.put<int32_t>(g.height);
  for (float f : {g.eyeLeftX, g.eyeRightX, g.eyeY, g.maskCx, g.maskCy, g.maskRx, g.maskRy}) o.put<float>(f);
  o.vec(m.mask);
  o.put<int32_t>(m.flowDims);
  if (m.flowDims > 0) {
    const FlowPatch& f = m.flow;
    for (float v : {f.u0, f.v0, f.step}) o.put<float>(v);
    for (int v : {f.width, f.height, f.rowBegin, f.rowEnd, f.colBegin, f.colEnd, f.pool, f.params.levels,
                  f.params.window, f.params.iterations, f.params.polyRadius})
      o.put<int32_t>(v);
    o.put<float>(f.params.polySigma);
    o.put<float>(f.params.regulariser);
  }
  const auto& b = m.basis;
  o.put<int32_t>(b.dims);
  o.put<int32_t>(b.count);
  o.put<float>(b.theta);
  o.put<float>(b.varianceKept);
  o.vec(b.psiQ12);
  o.vec(b.basisQ14);
  o.vec(b.basisScale);
  o.vec(b.sigma);
  for (const auto& r : b.toFeature) {
    o.put<int32_t>(r.mult);
    o.put<int32_t>(r.shift);
  }
  o.vec(b.eigenvalues);
  o.str(m.svrType);
  o.put<uint32_t>(static_cast<uint32_t>(m.groups.size()));
  for (const auto& gr : m.groups) {
    o.put<float>(gr.gamma);
    o.put<int32_t>(gr.gammaQ.mult);
    o.put<int32_t>(gr.gammaQ.shift);
    o.put<int32_t>(gr.featureBegin);
    o.put<int32_t>(gr.featureCount);
    o.put<int32_t>(gr.count);
    o.vec(gr.svQ10);
    o.put<uint32_t>(static_cast<uint32_t>(gr.faps.size()));
    for (const auto& f : gr.faps) {
      o.put<int32_t>(f.fap);
      o.put<int32_t>(f.supportVectors);
      o.vec(f.coefQ);
      o.put<float>(f.coefScale);
      o.put<float>(f.bias);
      o.put<double>(f.C);
      o.put<double>(f.epsilon);
      o.put<double>(f.nu);
      o.put<float>(f.cvRmse);
    }
  }
  o.str(m.summary);
  o.put<uint32_t>(crc32(o.buf));
  os.write(o.buf.data(), static_cast<std::streamsize>(o.buf.size()));
}

void writeModelFile(const std::string& path, const EriModel& m) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw ModelError(path + ": cannot open for writing");
    writeModel(out, m);
    out.flush();
    if (!out) throw ModelError(path + ": write failed");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) throw ModelError(path + ": cannot replace the file");
}

EriModel readModel(std::istream& is, const std::string& source) {
  const std::string buf{std::istreambuf_iterator<char>(is), {}};
  if (buf.size() < 12) throw ModelError(source + ": " + std::to_string(buf.size()) + " bytes: not an eriface model (.erim)");
  if (std::memcmp(buf.data(), kMagic, 4) != 0)
    throw ModelError(source + ": wrong magic (expected \"ERIM\"): not an eriface model (.erim)");
  uint32_t version = 0;
  std::memcpy(&version, buf.data() + 4, 4);
  if (version != EriModel::kVersion)
    throw ModelError(source + ": model format version " + std::to_string(version) + ", this eriface reads version " +
                     std::to_string(EriModel::kVersion) + ": retrain the model with this eriface");
  uint32_t stored = 0;
  std::memcpy(&stored, buf.data() + buf.size() - 4, 4);
  const uint32_t actual = crc32(std::string_view(buf.data(), buf.size() - 4));
  if (stored != actual)
    throw ModelError(source + ": CRC mismatch (stored " + std::to_string(stored) + ", computed " +
                     std::to_string(actual) + "): the file is corrupt or truncated");
  const std::string body = buf.substr(0, buf.size() - 4);
  In in{body, 8, source};
  EriModel m;
  auto& g = m.geometry;
  g.width = in.get<int32_t>();
  g.height = in.get<int32_t>();
  if (g.width < 8 || g.height < 8 || g.width > 512 || g.height > 512) in.fail("canonical size out of range");
  for (float* f : {&g.eyeLeftX, &g.eyeRightX, &g.eyeY, &g.maskCx, &g.maskCy, &g.maskRx, &g.maskRy}) *f = in.get<float>();
  m.mask = in.vec<uint16_t>(SIZE_MAX, "mask");
  for (uint16_t i : m.mask)
    if (i >= g.width * g.height) in.fail("mask index outside the canonical image");
  m.flowDims = in.get<int32_t>();
  if (m.flowDims < 0 || m.flowDims > 65536) in.fail("flow feature count out of range");
  if (m.flowDims > 0) {
    FlowPatch& f = m.flow;
    for (float* v : {&f.u0, &f.v0, &f.step}) *v = in.get<float>();
    for (int* v : {&f.width, &f.height, &f.rowBegin, &f.rowEnd, &f.colBegin, &f.colEnd, &f.pool, &f.params.levels,
                   &f.params.window, &f.params.iterations, &f.params.polyRadius})
      *v = in.get<int32_t>();
    f.params.polySigma = in.get<float>();
    f.params.regulariser = in.get<float>();
    if (const std::string why = f.check(); !why.empty()) in.fail("mouth flow patch: " + why);
    if (f.dims() != m.flowDims) in.fail("flow feature count differs from the patch's");
  }
  auto& b = m.basis;
  b.dims = in.get<int32_t>();
  b.count = in.get<int32_t>();
  if (b.dims != static_cast<int>(m.inputSize())) in.fail("basis dimension differs from the mask size plus the flow features");
  if (b.count < 1 || b.count > 1024) in.fail("eigen-ERI count out of range");
  b.theta = in.get<float>();
  b.varianceKept = in.get<float>();
  const size_t P = static_cast<size_t>(b.dims), J = static_cast<size_t>(b.count);
  b.psiQ12 = in.vec<int16_t>(P, "psi");
  b.basisQ14 = in.vec<int16_t>(P * J, "basis");
  b.basisScale = in.vec<float>(J, "basis scales");
  b.sigma = in.vec<float>(J, "feature scales");
  b.toFeature.resize(J);
  for (auto& r : b.toFeature) {
    r.mult = in.get<int32_t>();
    r.shift = in.get<int32_t>();
  }
  b.eigenvalues = in.vec<float>(SIZE_MAX, "eigenvalues");
  m.svrType = in.str();
  const uint32_t ng = in.get<uint32_t>();
  if (ng > 68) in.fail("too many SVR groups");
  for (uint32_t k = 0; k < ng; ++k) {
    SvrGroup gr;
    gr.gamma = in.get<float>();
    gr.gammaQ.mult = in.get<int32_t>();
    gr.gammaQ.shift = in.get<int32_t>();
    gr.featureBegin = in.get<int32_t>();
    gr.featureCount = in.get<int32_t>();
    if (gr.featureBegin < 0 || gr.featureCount < 1 || gr.featureCount > b.count || gr.featureBegin > b.count - gr.featureCount)
      in.fail("SVR group features " + std::to_string(gr.featureBegin) + "+" + std::to_string(gr.featureCount) +
              " outside the " + std::to_string(b.count) + " eigen-ERIs");
    gr.count = in.get<int32_t>();
    // At most 2^17 support vectors: a coefficient (|q| <= 2^23) times a kernel value (Q22)
    // is below 2^45, and their sum below 2^62.
    if (gr.count < 0 || gr.count > (1 << 17)) in.fail("support vector count out of range");
    gr.svQ10 = in.vec<int16_t>(static_cast<size_t>(gr.count) * static_cast<size_t>(gr.featureCount), "support vectors");
    for (int16_t v : gr.svQ10)
      if (v < -8191 || v > 8191) in.fail("a support vector outside +-8 (Q10)");
    const uint32_t nf = in.get<uint32_t>();
    if (nf > 68) in.fail("too many FAPs in a group");
    for (uint32_t i = 0; i < nf; ++i) {
      SvrFap f;
      f.fap = in.get<int32_t>();
      if (f.fap < 1 || f.fap > 68) in.fail("FAP number " + std::to_string(f.fap) + " outside 1-68");
      f.supportVectors = in.get<int32_t>();
      f.coefQ = in.vec<int32_t>(static_cast<size_t>(gr.count), "coefficients");
      for (int32_t q : f.coefQ)
        if (q < -(1 << 23) || q > (1 << 23)) in.fail("FAP " + std::to_string(f.fap) + ": a coefficient outside +-2^23");
      f.coefScale = in.get<float>();
      f.bias = in.get<float>();
      f.C = in.get<double>();
      f.epsilon = in.get<double>();
      f.nu = in.get<double>();
      f.cvRmse = in.get<float>();
      gr.faps.push_back(std::move(f));
    }
    m.groups.push_back(std::move(gr));
  }
  m.summary = in.str();
  if (in.pos != body.size()) in.fail("trailing bytes after the model");
  return m;
}

EriModel readModelFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ModelError(path + ": cannot open the model file");
  return readModel(in, path);
}

// ---- inference ----------------------------------------------------------------------------
EriEngine::EriEngine(const EriModel& m)
    : m_(m),
      features_(static_cast<size_t>(m.basis.count)),
      featuresQ10_(static_cast<size_t>(m.basis.count)),
      centred_(static_cast<size_t>(m.basis.dims)) {
  int maxCount = 0;
  for (const auto& g : m.groups) maxCount = std::max(maxCount, g.count);
  kernel_.resize(static_cast<size_t>(maxCount));
  // |sv|^2 of every support vector (Q20), for the kernel's distance below.
  for (const auto& g : m.groups) {
    const auto F = static_cast<size_t>(g.featureCount);
    std::vector<int64_t> norms(static_cast<size_t>(g.count));
    for (int s = 0; s < g.count; ++s) {
      const int16_t* sv = g.svQ10.data() + static_cast<size_t>(s) * F;
      norms[static_cast<size_t>(s)] = dot(sv, sv, F);
    }
    svNorm_.push_back(std::move(norms));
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
    const size_t F = static_cast<size_t>(g.featureCount);
    const int16_t* zg = zq + g.featureBegin;
    // |z - sv|^2 = |z|^2 + |sv|^2 - 2 z.sv, exactly in integers (the same d2 as summing the
    // squared differences, in one pass over each support vector instead of two; |z|, |sv|
    // <= 2^13 in Q10, both clamp at +-8: the preconditions of dot()).
    const int64_t zz = dot(zg, zg, F);
    const int64_t* norms = svNorm_[gi].data();
    for (int s = 0; s < g.count; ++s) {
      const int16_t* sv = g.svQ10.data() + static_cast<size_t>(s) * F;
      const int64_t d2 = zz + norms[s] - 2 * dot(zg, sv, F);  // Q20
      // gamma * d^2 in Q20. The requantiser's multiplier is < 2^31, so d2 must stay below
      // 2^32 for the product to fit 64 bits; a larger d2 (a face far from every support
      // vector) loses its 8 low bits first, which a kernel argument that large never misses.
      const int64_t t = d2 < (int64_t{1} << 32) ? g.gammaQ.apply(d2) : g.gammaQ.apply(d2 >> 8) << 8;
      kernel_[static_cast<size_t>(s)] = expQ22(t);
    }
    for (const SvrFap& f : g.faps) {
      int64_t acc = 0;
      for (int s = 0; s < g.count; ++s) acc += static_cast<int64_t>(f.coefQ[static_cast<size_t>(s)]) * kernel_[static_cast<size_t>(s)];
      faps[out++] = static_cast<float>(static_cast<double>(acc) * f.coefScale / 4194304.0) + f.bias;  // kernel Q22
    }
  }
}

void EriEngine::estimate(std::span<const int16_t> eriQ12, std::span<float> faps) {
  project(eriQ12, features_);
  predict(features_, faps);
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
      for (int s = 0; s < g.count; ++s) acc += f.coefQ[static_cast<size_t>(s)] * static_cast<double>(f.coefScale) * k[static_cast<size_t>(s)];
      faps[out++] = static_cast<float>(acc + f.bias);
    }
  }
}

}  // namespace eriface
