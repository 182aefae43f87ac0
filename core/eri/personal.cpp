#include "eri/personal.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "fap/fap_types.hpp"
#include "util/codec.hpp"

namespace eriface {
namespace {

constexpr char kMagic[4] = {'E', 'R', 'I', 'P'};
constexpr int kMaxInputs = 4096;
constexpr int kMaxShift = 40;

[[noreturn]] void fail(const std::string& source, const std::string& what) {
  throw PersonalModelError(source + ": " + what);
}

int modelIndexOf(const std::vector<int>& faps, int fap) {
  const auto it = std::find(faps.begin(), faps.end(), fap);
  return it == faps.end() ? -1 : static_cast<int>(it - faps.begin());
}

}  // namespace

uint32_t personalModelKey(const EriModel& m) {
  // The encoding's own CRC (its last four bytes): the CRC of the whole file, CRC included,
  // is the same constant for every file.
  const std::string bytes = encodeModel(m, m.formatVersion);
  uint32_t key = 0;
  std::memcpy(&key, bytes.data() + bytes.size() - 4, 4);
  return key;
}

PersonalModel personalLayout(const EriModel& generic, int features) {
  PersonalModel p;
  p.modelKey = personalModelKey(generic);
  p.featureCount = std::clamp(features, 0, generic.basis.count);
  for (int fap : generic.faps())
    if (fap < 48 || fap > 50) p.inputFaps.push_back(fap);
  return p;
}

int32_t personalFapQ4(float fap) {
  if (!std::isfinite(fap)) return 0;
  const float c = std::clamp(fap, -kPersonalMaxFap, kPersonalMaxFap);
  return static_cast<int32_t>(std::lround(c * 16.0f));
}

PersonalApplier::PersonalApplier(const EriModel& generic, const PersonalModel& p) : p_(p) {
  if (p.modelKey != personalModelKey(generic))
    throw PersonalModelError("the personal model was fitted on another generic model; enroll again");
  if (p.featureCount < 0 || p.featureCount > generic.basis.count)
    throw PersonalModelError("the personal model reads " + std::to_string(p.featureCount) +
                             " eigen-ERI features, the model has " + std::to_string(generic.basis.count));
  const std::vector<int> faps = generic.faps();
  for (int fap : p.inputFaps) {
    const int i = modelIndexOf(faps, fap);
    if (i < 0) throw PersonalModelError("the personal model reads FAP " + std::to_string(fap) + ", not in the model");
    inputIndex_.push_back(i);
  }
  for (const PersonalOutput& o : p.outputs) {
    const int i = modelIndexOf(faps, o.fap);
    if (i < 0) throw PersonalModelError("the personal model sets FAP " + std::to_string(o.fap) + ", not in the model");
    if (o.weightQ.size() != p.inputs())
      throw PersonalModelError("FAP " + std::to_string(o.fap) + ": " + std::to_string(o.weightQ.size()) +
                               " weights for " + std::to_string(p.inputs()) + " inputs");
    outputIndex_.push_back(i);
  }
  z_.assign(p.inputs(), 0);
}

std::span<const int32_t> PersonalApplier::input(std::span<const int16_t> features, std::span<const float> faps) {
  const size_t k = static_cast<size_t>(p_.featureCount);
  for (size_t j = 0; j < k; ++j) z_[j] = features[j];
  for (size_t j = 0; j < inputIndex_.size(); ++j) z_[k + j] = personalFapQ4(faps[static_cast<size_t>(inputIndex_[j])]);
  return z_;
}

void PersonalApplier::apply(std::span<const int16_t> features, std::span<float> faps) {
  input(features, faps);
  for (size_t o = 0; o < p_.outputs.size(); ++o) {
    const PersonalOutput& out = p_.outputs[o];
    // |weightQ| <= 2^23 (decode checks) and |z| <= 2^17: each product < 2^40, the sum of
    // at most 4096 of them < 2^52.
    int64_t acc = 0;
    for (size_t j = 0; j < z_.size(); ++j) acc += static_cast<int64_t>(out.weightQ[j]) * z_[j];
    faps[static_cast<size_t>(outputIndex_[o])] =
        static_cast<float>(std::ldexp(static_cast<double>(acc), -out.shift)) + out.bias;
  }
}

float applyPersonalFloat(const PersonalOutput& o, const PersonalModel& p, std::span<const float> features,
                         std::span<const float> inputFaps) {
  // The weights per real unit (a feature, a FAPU), the inputs unrounded, in double.
  double s = o.bias;
  const size_t k = static_cast<size_t>(p.featureCount);
  for (size_t j = 0; j < k; ++j) s += std::ldexp(static_cast<double>(o.weightQ[j]), 12 - o.shift) * features[j];
  for (size_t j = 0; j < p.inputFaps.size(); ++j)
    s += std::ldexp(static_cast<double>(o.weightQ[k + j]), 4 - o.shift) *
         std::clamp(static_cast<double>(inputFaps[j]), -double{kPersonalMaxFap}, double{kPersonalMaxFap});
  return static_cast<float>(s);
}

std::string encodePersonal(const PersonalModel& p) {
  ByteWriter w;
  w.bytes(kMagic, 4);
  w.put<uint32_t>(PersonalModel::kVersion);
  w.put<uint32_t>(p.modelKey);
  w.put<int32_t>(p.featureCount);
  w.vec(p.inputFaps);
  w.put<int32_t>(p.frames);
  w.put<int32_t>(p.expressions);
  w.put<uint32_t>(static_cast<uint32_t>(p.outputs.size()));
  for (const PersonalOutput& o : p.outputs) {
    w.put<int32_t>(o.fap);
    w.put<float>(o.bias);
    w.put<int32_t>(o.shift);
    w.vec(o.weightQ);
    w.put<float>(o.cvRmse);
    w.put<float>(o.rescaleCvRmse);
    w.put<float>(o.ridge);
  }
  return w.finish();
}

PersonalModel decodePersonal(std::string_view b, const std::string& source) {
  if (b.size() < 16) fail(source, "truncated (" + std::to_string(b.size()) + " bytes)");
  if (std::memcmp(b.data(), kMagic, 4) != 0) fail(source, "wrong magic: not an eriface personal model");
  if (!crcMatches(b)) fail(source, "CRC mismatch: the file is corrupt; enroll again (or eriface enroll --forget)");
  PersonalModel p;
  try {
    ByteReader in(b.substr(0, b.size() - 4), 4);
    const uint32_t version = in.get<uint32_t>();
    if (version != PersonalModel::kVersion)
      fail(source, "format version " + std::to_string(version) + ", this build reads version " +
                       std::to_string(PersonalModel::kVersion) + "; enroll again");
    p.modelKey = in.get<uint32_t>();
    p.featureCount = in.get<int32_t>();
    if (p.featureCount < 0 || p.featureCount > kMaxInputs)
      fail(source, "implausible feature count " + std::to_string(p.featureCount));
    p.inputFaps = in.vec<int>(SIZE_MAX, "input FAPs");
    if (p.inputs() > static_cast<size_t>(kMaxInputs)) fail(source, "implausible input count");
    for (int fap : p.inputFaps)
      if (fap < 1 || fap > kNumFaps) fail(source, "input FAP " + std::to_string(fap) + " out of range");
    p.frames = in.get<int32_t>();
    p.expressions = in.get<int32_t>();
    const uint32_t n = in.get<uint32_t>();
    if (n > static_cast<uint32_t>(kNumFaps)) fail(source, "implausible output count " + std::to_string(n));
    for (uint32_t i = 0; i < n; ++i) {
      PersonalOutput o;
      o.fap = in.get<int32_t>();
      if (o.fap < 1 || o.fap > kNumFaps) fail(source, "output FAP " + std::to_string(o.fap) + " out of range");
      o.bias = in.get<float>();
      o.shift = in.get<int32_t>();
      if (!std::isfinite(o.bias) || std::fabs(o.bias) > 4 * kPersonalMaxFap || o.shift < 0 || o.shift > kMaxShift)
        fail(source, "FAP " + std::to_string(o.fap) + ": implausible bias or shift");
      o.weightQ = in.vec<int32_t>(p.inputs(), "weights");
      for (int32_t q : o.weightQ)
        if (q > (1 << 23) || q < -(1 << 23)) fail(source, "FAP " + std::to_string(o.fap) + ": weight out of range");
      o.cvRmse = in.get<float>();
      o.rescaleCvRmse = in.get<float>();
      o.ridge = in.get<float>();
      p.outputs.push_back(std::move(o));
    }
    if (in.remaining() != 0) fail(source, std::to_string(in.remaining()) + " bytes after the last output");
  } catch (const DecodeError& e) {
    fail(source, std::string(e.what()) + " at byte " + std::to_string(e.at()));
  }
  return p;
}

}  // namespace eriface
