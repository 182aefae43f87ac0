#include "eri/calibration_file.hpp"

#include <cstring>

#include "util/codec.hpp"

namespace eriface {

namespace {

constexpr char kMagic[4] = {'E', 'R', 'I', 'C'};
constexpr uint32_t kVersion = 2;  // 1: no mouth patch (still read)
constexpr size_t kHeader = 4 + 4 * 4 + 4;

[[noreturn]] void fail(const std::string& source, const std::string& what) {
  throw CalibrationFileError(source + ": " + what);
}

}  // namespace

std::string encodeCalibration(const NeutralRecord& r) {
  ByteWriter w;
  w.bytes(kMagic, 4);
  w.put<uint32_t>(kVersion);
  w.put<uint32_t>(static_cast<uint32_t>(r.geometry.width));
  w.put<uint32_t>(static_cast<uint32_t>(r.geometry.height));
  w.put<uint32_t>(static_cast<uint32_t>(r.frames));
  w.put<float>(r.meanLevel);
  for (uint16_t v : r.meanQ8) w.put<uint16_t>(v);
  w.put<uint32_t>(static_cast<uint32_t>(r.flowReference.size()));
  w.bytes(r.flowReference.data(), r.flowReference.size());
  return w.finish();
}

NeutralRecord decodeCalibration(std::string_view b, const CanonicalGeometry& g, const std::string& source) {
  if (b.size() < kHeader + 4) fail(source, "truncated (" + std::to_string(b.size()) + " bytes)");
  if (std::memcmp(b.data(), kMagic, 4) != 0) fail(source, "wrong magic: not an eriface calibration file");
  ByteReader in(b, 4);
  const uint32_t version = in.get<uint32_t>();
  if (version != kVersion && version != 1)
    fail(source, "format version " + std::to_string(version) + ", this build reads versions 1 and " +
                     std::to_string(kVersion) + "; calibrate again");
  const uint32_t w = in.get<uint32_t>(), h = in.get<uint32_t>(), frames = in.get<uint32_t>();
  const float level = in.get<float>();
  if (w > 1024 || h > 1024) fail(source, "implausible size " + std::to_string(w) + "x" + std::to_string(h));
  size_t patch = 0;
  const size_t patchAt = kHeader + static_cast<size_t>(w) * h * 2;
  if (version >= 2) {
    if (b.size() < patchAt + 8) fail(source, "truncated (" + std::to_string(b.size()) + " bytes)");
    ByteReader at(b, patchAt);
    patch = at.get<uint32_t>();
    if (patch > 1u << 20) fail(source, "implausible mouth patch of " + std::to_string(patch) + " bytes");
  }
  const size_t need = patchAt + (version >= 2 ? 4 + patch : 0) + 4;
  if (b.size() != need)
    fail(source, "truncated or padded: " + std::to_string(b.size()) + " bytes, expected " + std::to_string(need));
  if (!crcMatches(b)) fail(source, "CRC mismatch: the file is corrupt; calibrate again");
  if (static_cast<int>(w) != g.width || static_cast<int>(h) != g.height)
    fail(source, "made for a " + std::to_string(w) + "x" + std::to_string(h) + " canonical face, the model uses " +
                     std::to_string(g.width) + "x" + std::to_string(g.height) + "; calibrate again");
  NeutralRecord r;
  r.geometry = g;
  r.frames = static_cast<int>(frames);
  r.meanLevel = level;
  r.meanQ8.resize(static_cast<size_t>(w) * h);
  for (auto& v : r.meanQ8) v = in.get<uint16_t>();
  if (version >= 2) {
    in.get<uint32_t>();
    const std::string_view p = in.bytes(patch, "truncated mouth patch");
    r.flowReference.assign(p.begin(), p.end());
  }
  return r;
}

}  // namespace eriface
