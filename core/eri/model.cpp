// The .erim file format (util/codec.hpp: little-endian, CRC-32 at the end).
#include "eri/model.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <istream>
#include <iterator>
#include <ostream>

#include "util/codec.hpp"
#include "util/read_file.hpp"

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

}  // namespace

std::string encodeModel(const EriModel& m, uint32_t version) {
  ByteWriter o;
  o.bytes(kMagic, 4);
  if (version != 6 && version != 7 && version != EriModel::kVersion)
    throw std::invalid_argument("model format " + std::to_string(version) + " cannot be written");
  o.put<uint32_t>(version);
  const auto& g = m.geometry;
  o.put<int32_t>(g.width);
  o.put<int32_t>(g.height);
  for (float f : {g.eyeLeftX, g.eyeRightX, g.eyeY, g.maskCx, g.maskCy, g.maskRx, g.maskRy}) o.put<float>(f);
  o.vec(m.mask);
  o.put<int32_t>(static_cast<int32_t>(m.flows.size()));
  for (const FlowPatch& f : m.flows) {
    for (float v : {f.u0, f.v0, f.step}) o.put<float>(v);
    for (int v : {f.width, f.height, f.rowBegin, f.rowEnd, f.colBegin, f.colEnd, f.pool, f.params.levels,
                  f.params.window, f.params.iterations, f.params.polyRadius})
      o.put<int32_t>(v);
    o.put<float>(f.params.polySigma);
    o.put<float>(f.params.regulariser);
  }
  o.put<uint32_t>(static_cast<uint32_t>(m.light));
  const auto& b = m.basis;
  o.put<int32_t>(b.dims);
  o.put<int32_t>(b.count);
  o.put<float>(b.theta);
  o.put<float>(b.varianceKept);
  o.vec(b.psiQ12);
  // Each basis row as its non-zero span (begin, end, the values in between): a region's row
  // is zero outside the region, and dense rows would be two thirds zeros.
  {
    const size_t P = static_cast<size_t>(b.dims);
    for (size_t j = 0; j < static_cast<size_t>(b.count); ++j) {
      const int16_t* row = b.basisQ14.data() + j * P;
      size_t begin = 0, end = P;
      while (begin < P && row[begin] == 0) ++begin;
      while (end > begin && row[end - 1] == 0) --end;
      o.put<uint32_t>(static_cast<uint32_t>(begin));
      o.put<uint32_t>(static_cast<uint32_t>(end));
      if (end > begin) o.bytes(row + begin, (end - begin) * sizeof(int16_t));
    }
  }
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
      if (version >= 7) {
        o.vec(f.linearQ);
        o.put<float>(f.linearScale);
      } else if (f.hasLinear()) {
        throw std::invalid_argument("model format 6 has no linear terms (FAP " + std::to_string(f.fap) + " has one)");
      }
      if (version >= 8) {
        o.vec(f.linearEriQ);
      } else if (!f.linearEriQ.empty()) {
        throw std::invalid_argument("model format " + std::to_string(version) + " has no linear ERI weights (FAP " +
                                    std::to_string(f.fap) + " has them)");
      }
    }
  }
  o.str(m.summary);
  return o.finish();
}

void writeModel(std::ostream& os, const EriModel& m) {
  const std::string bytes = encodeModel(m);
  os.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

namespace {

EriModel decodeBody(ByteReader& in, uint32_t version);

}  // namespace

EriModel decodeModel(std::string_view buf, const std::string& source) {
  if (buf.size() < 12)
    throw ModelError(source + ": " + std::to_string(buf.size()) + " bytes: not an eriface model (.erim)");
  if (std::memcmp(buf.data(), kMagic, 4) != 0)
    throw ModelError(source + ": wrong magic (expected \"ERIM\"): not an eriface model (.erim)");
  uint32_t version = 0;
  std::memcpy(&version, buf.data() + 4, 4);
  if (version != EriModel::kVersion && version != 6 && version != 7)
    throw ModelError(source + ": model format version " + std::to_string(version) +
                     ", this eriface reads versions 6 to " + std::to_string(EriModel::kVersion) +
                     ": retrain the model with this eriface");
  uint32_t stored = 0, actual = 0;
  if (!crcMatches(buf, &stored, &actual))
    throw ModelError(source + ": CRC mismatch (stored " + std::to_string(stored) + ", computed " +
                     std::to_string(actual) + "): the file is corrupt or truncated");
  ByteReader in(buf.substr(0, buf.size() - 4), 8);
  try {
    return decodeBody(in, version);
  } catch (const DecodeError& e) {
    throw ModelError(source + ": " + e.what() + " (at byte " + std::to_string(e.at()) +
                     "); the model file is corrupt or truncated: retrain it or copy it again");
  }
}

EriModel readModel(std::istream& is, const std::string& source) {
  const std::string buf{std::istreambuf_iterator<char>(is), {}};
  return decodeModel(buf, source);
}

namespace {

// A FAP's linear term (format 7): none, or one weight per flow feature of the input. The
// engine sums |q| <= 2^23 times flow features below 2^13 (Q9, clamped at 12 px) over at
// most 2^14 features (2^50 in int64); the scale keeps the term finite and within range.
void readLinear(ByteReader& in, uint32_t version, int flowDims, size_t maskPixels, SvrFap& f) {
  const std::string what = "FAP " + std::to_string(f.fap) + ": ";
  f.linearQ = in.vec<int32_t>(SIZE_MAX, "linear weights");
  if (!f.linearQ.empty() && f.linearQ.size() != static_cast<size_t>(flowDims))
    in.fail(what + std::to_string(f.linearQ.size()) + " linear weights for " + std::to_string(flowDims) +
            " flow features");
  for (int32_t q : f.linearQ)
    if (q < -(1 << 23) || q > (1 << 23)) in.fail(what + "a linear weight outside +-2^23");
  f.linearScale = in.get<float>();
  if (!(std::isfinite(f.linearScale) && f.linearScale >= 0 && f.linearScale <= 1e-2f))
    in.fail(what + "linear scale " + std::to_string(f.linearScale) + " out of range");
  if (version < 8) return;
  // Format 8: the weights on the ERI's pixels, |q| <= 2^23 times a ratio less 1 in Q12
  // (|x| < 2^14) over at most 2^20 pixels: below 2^57 in int64.
  f.linearEriQ = in.vec<int32_t>(SIZE_MAX, "linear ERI weights");
  if (!f.linearEriQ.empty() && maskPixels > (size_t{1} << 20))
    in.fail(what + "linear ERI weights over " + std::to_string(maskPixels) + " mask pixels (at most 2^20)");
  if (!f.linearEriQ.empty() && f.linearEriQ.size() != maskPixels)
    in.fail(what + std::to_string(f.linearEriQ.size()) + " linear ERI weights for " + std::to_string(maskPixels) +
            " mask pixels");
  for (int32_t q : f.linearEriQ)
    if (q < -(1 << 23) || q > (1 << 23)) in.fail(what + "a linear ERI weight outside +-2^23");
}

EriModel decodeBody(ByteReader& in, uint32_t version) {
  EriModel m;
  m.formatVersion = version;
  auto& g = m.geometry;
  g.width = in.get<int32_t>();
  g.height = in.get<int32_t>();
  if (g.width < 8 || g.height < 8 || g.width > 512 || g.height > 512) in.fail("canonical size out of range");
  for (float* f : {&g.eyeLeftX, &g.eyeRightX, &g.eyeY, &g.maskCx, &g.maskCy, &g.maskRx, &g.maskRy})
    *f = in.get<float>();
  // Every number the device computes with is checked, not only the checksum: a file that
  // passes its CRC may still have been written wrong, and a NaN eye or a negative kernel
  // multiplier must not reach the frame path.
  const auto inside = [](float v, float lo, float hi) { return std::isfinite(v) && v >= lo && v <= hi; };
  const float W = static_cast<float>(g.width), H = static_cast<float>(g.height);
  if (!inside(g.eyeLeftX, 0, W) || !inside(g.eyeRightX, 0, W) || !inside(g.eyeY, 0, H) ||
      std::fabs(g.eyeRightX - g.eyeLeftX) < 2)
    in.fail("canonical eye positions outside the canonical face (or not two eyes)");
  if (!inside(g.maskCx, 0, W) || !inside(g.maskCy, 0, H) || !inside(g.maskRx, 1, W) || !inside(g.maskRy, 1, H))
    in.fail("face mask ellipse outside the canonical face");
  m.mask = in.vec<uint16_t>(SIZE_MAX, "mask");
  for (uint16_t i : m.mask)
    if (i >= g.width * g.height) in.fail("mask index outside the canonical image");
  const int32_t patches = in.get<int32_t>();
  if (patches < 0 || patches > 4) in.fail("flow patch count out of range (0-4)");
  m.flows.resize(static_cast<size_t>(patches));
  for (size_t k = 0; k < m.flows.size(); ++k) {
    FlowPatch& f = m.flows[k];
    for (float* v : {&f.u0, &f.v0, &f.step}) *v = in.get<float>();
    for (int* v : {&f.width, &f.height, &f.rowBegin, &f.rowEnd, &f.colBegin, &f.colEnd, &f.pool, &f.params.levels,
                   &f.params.window, &f.params.iterations, &f.params.polyRadius})
      *v = in.get<int32_t>();
    f.params.polySigma = in.get<float>();
    f.params.regulariser = in.get<float>();
    if (const std::string why = f.check(); !why.empty()) in.fail("flow patch " + std::to_string(k) + ": " + why);
  }
  const uint32_t light = in.get<uint32_t>();
  if (light > static_cast<uint32_t>(EriLight::MedianHalves))
    in.fail("unknown light normalisation " + std::to_string(light));
  m.light = static_cast<EriLight>(light);
  auto& b = m.basis;
  b.dims = in.get<int32_t>();
  b.count = in.get<int32_t>();
  if (b.dims != static_cast<int>(m.inputSize()))
    in.fail("basis dimension differs from the mask size plus the flow features");
  if (b.count < 1 || b.count > 1024) in.fail("eigen-ERI count out of range");
  b.theta = in.get<float>();
  b.varianceKept = in.get<float>();
  if (!(b.theta >= 0 && b.theta <= 1) || !(b.varianceKept >= 0 && b.varianceKept <= 1))
    in.fail("variance threshold or variance kept outside 0-1");
  const size_t P = static_cast<size_t>(b.dims), J = static_cast<size_t>(b.count);
  b.psiQ12 = in.vec<int16_t>(P, "psi");
  // The rows are stored sparse: bound the dense matrix before allocating it (the default
  // model's is 1.4 M entries).
  if (P * J > (size_t{1} << 24)) in.fail("basis of " + std::to_string(P) + " x " + std::to_string(J) + " is too large");
  b.basisQ14.assign(P * J, 0);
  for (size_t j = 0; j < J; ++j) {
    const uint32_t begin = in.get<uint32_t>(), end = in.get<uint32_t>();
    if (begin > end || end > P) in.fail("basis row " + std::to_string(j) + ": span outside the input");
    const std::string_view v = in.bytes((end - begin) * sizeof(int16_t), "basis: unexpected end of file");
    if (!v.empty()) std::memcpy(b.basisQ14.data() + j * P + begin, v.data(), v.size());
  }
  b.basisScale = in.vec<float>(J, "basis scales");
  b.sigma = in.vec<float>(J, "feature scales");
  for (size_t j = 0; j < J; ++j)
    if (!(std::isfinite(b.basisScale[j]) && b.basisScale[j] > 0 && std::isfinite(b.sigma[j]) && b.sigma[j] > 0))
      in.fail("eigen-ERI " + std::to_string(j) + ": its scale or its feature scale is not a positive number");
  b.toFeature.resize(J);
  for (auto& r : b.toFeature) {
    r.mult = in.get<int32_t>();
    r.shift = in.get<int32_t>();
    // Requant::of's range: a multiplier in [2^30, 2^31) and a right shift of 1-62 (or 0).
    const int64_t magnitude = std::abs(int64_t{r.mult});
    if (r.shift < 0 || r.shift > 62 ||
        (r.mult != 0 && (r.shift < 1 || magnitude < (int64_t{1} << 30) || magnitude >= (int64_t{1} << 31))))
      in.fail("a feature requantiser outside its range (multiplier " + std::to_string(r.mult) + ", shift " +
              std::to_string(r.shift) + ")");
  }
  b.eigenvalues = in.vec<float>(SIZE_MAX, "eigenvalues");
  for (float e : b.eigenvalues)
    if (!std::isfinite(e)) in.fail("an eigenvalue that is not a number");
  m.svrType = in.str();
  if (m.svrType != "epsilon" && m.svrType != "nu") in.fail("unknown SVR type '" + m.svrType + "'");
  const uint32_t ng = in.get<uint32_t>();
  if (ng > 68) in.fail("too many SVR groups");
  for (uint32_t k = 0; k < ng; ++k) {
    SvrGroup gr;
    gr.gamma = in.get<float>();
    gr.gammaQ.mult = in.get<int32_t>();
    gr.gammaQ.shift = in.get<int32_t>();
    // The kernel's argument gamma * d^2 must be >= 0 (expQ22's table starts at 0) and the
    // product of d^2 (< 2^32) and the multiplier must fit 64 bits.
    if (!(std::isfinite(gr.gamma) && gr.gamma > 0) || gr.gammaQ.mult < (1 << 30) || gr.gammaQ.shift < 1 ||
        gr.gammaQ.shift > 62)
      in.fail("SVR group " + std::to_string(k) + ": gamma " + std::to_string(gr.gamma) + " (multiplier " +
              std::to_string(gr.gammaQ.mult) + ", shift " + std::to_string(gr.gammaQ.shift) +
              ") is not a valid kernel width");
    gr.featureBegin = in.get<int32_t>();
    gr.featureCount = in.get<int32_t>();
    if (gr.featureBegin < 0 || gr.featureCount < 1 || gr.featureCount > b.count ||
        gr.featureBegin > b.count - gr.featureCount)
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
      for (const SvrGroup& other : m.groups)
        for (const SvrFap& o : other.faps)
          if (o.fap == f.fap) in.fail("FAP " + std::to_string(f.fap) + " has two SVRs");
      for (const SvrFap& o : gr.faps)
        if (o.fap == f.fap) in.fail("FAP " + std::to_string(f.fap) + " has two SVRs");
      f.supportVectors = in.get<int32_t>();
      if (f.supportVectors < 0 || f.supportVectors > gr.count)
        in.fail("FAP " + std::to_string(f.fap) + ": support vector count outside its group's");
      f.coefQ = in.vec<int32_t>(static_cast<size_t>(gr.count), "coefficients");
      for (int32_t q : f.coefQ)
        if (q < -(1 << 23) || q > (1 << 23)) in.fail("FAP " + std::to_string(f.fap) + ": a coefficient outside +-2^23");
      f.coefScale = in.get<float>();
      f.bias = in.get<float>();
      f.C = in.get<double>();
      f.epsilon = in.get<double>();
      f.nu = in.get<double>();
      f.cvRmse = in.get<float>();
      // The output is acc * coefScale / 2^22 + bias with |acc| < 2^62: finite when these
      // are, and FAP values (head rotations in 1e-5 rad the largest) stay within 1e6.
      if (!(std::isfinite(f.coefScale) && std::fabs(f.coefScale) <= 1e3f) ||
          !(std::isfinite(f.bias) && std::fabs(f.bias) <= 1e6f))
        in.fail("FAP " + std::to_string(f.fap) + ": coefficient scale " + std::to_string(f.coefScale) + " or bias " +
                std::to_string(f.bias) + " out of range");
      if (version >= 7) readLinear(in, version, m.flowDims(), m.mask.size(), f);
      gr.faps.push_back(std::move(f));
    }
    m.groups.push_back(std::move(gr));
  }
  m.summary = in.str();
  if (in.remaining() != 0) in.fail("trailing bytes after the model");
  return m;
}

}  // namespace

EriModel readModelFile(const std::string& path) {
  std::string bytes;
  try {
    bytes = readFileCapped(path, kMaxModelBytes, "model");
  } catch (const FileReadError& e) {
    if (e.kind() == FileReadError::Kind::Missing)
      throw ModelError(path + ": cannot open the model file (no such file)");
    throw ModelError(e.what());
  }
  return decodeModel(bytes, path);
}

}  // namespace eriface
