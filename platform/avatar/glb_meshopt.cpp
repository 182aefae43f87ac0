// The .glb container (glTF 2.0 §4.4) and the decoding of EXT_meshopt_compression views
// (the Khronos extension: modes ATTRIBUTES, TRIANGLES, INDICES; filters NONE, OCTAHEDRAL,
// QUATERNION, EXPONENTIAL) through meshoptimizer's decoders.
#include "avatar/glb_meshopt.hpp"

#include <meshoptimizer.h>

#include <cstdint>
#include <cstring>
#include <nlohmann/json.hpp>
#include <vector>

#include "avatar/gltf_avatar.hpp"

namespace eriface {
namespace {

constexpr uint32_t kMagic = 0x46546C67;  // "glTF"
constexpr uint32_t kJson = 0x4E4F534A;   // "JSON"
constexpr uint32_t kBin = 0x004E4942;    // "BIN\0"
constexpr uint64_t kMaxDecoded = 512u << 20;
const char* const kExt = "EXT_meshopt_compression";

uint32_t u32(const std::string& b, size_t at) {
  uint32_t v;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}

void putU32(std::string& b, uint32_t v) { b.append(reinterpret_cast<const char*>(&v), 4); }

struct Glb {
  std::string json, bin;
  bool hasBin = false;
};

Glb splitGlb(const std::string& b, const std::string& name) {
  auto bad = [&](const std::string& why) { return AvatarFileError(name + ": not a valid .glb: " + why); };
  if (b.size() < 20 || u32(b, 0) != kMagic) throw bad("no glTF header");
  if (u32(b, 4) != 2) throw bad("container version " + std::to_string(u32(b, 4)) + ", only glTF 2.0 is read");
  const uint64_t total = u32(b, 8);
  if (total > b.size())
    throw bad("the header says " + std::to_string(total) + " bytes, the file has " + std::to_string(b.size()) +
              " (cut short?)");
  Glb g;
  uint64_t at = 12;
  for (int chunk = 0; at + 8 <= total; ++chunk) {
    const uint64_t len = u32(b, static_cast<size_t>(at)), type = u32(b, static_cast<size_t>(at + 4));
    if (at + 8 + len > total) throw bad("chunk " + std::to_string(chunk) + " runs past the end of the file");
    const std::string data = b.substr(static_cast<size_t>(at + 8), static_cast<size_t>(len));
    if (chunk == 0 && type != kJson) throw bad("the first chunk is not JSON");
    if (chunk == 0) g.json = data;
    if (chunk == 1 && type == kBin) {
      g.bin = data;
      g.hasBin = true;
    }
    at += 8 + len;
  }
  if (g.json.empty()) throw bad("no JSON chunk");
  return g;
}

std::string joinGlb(const std::string& json, const std::string& bin, bool hasBin) {
  std::string j = json, d = bin;
  while (j.size() % 4) j.push_back(' ');
  while (d.size() % 4) d.push_back('\0');
  std::string out;
  putU32(out, kMagic);
  putU32(out, 2);
  putU32(out, static_cast<uint32_t>(12 + 8 + j.size() + (hasBin ? 8 + d.size() : 0)));
  putU32(out, static_cast<uint32_t>(j.size()));
  putU32(out, kJson);
  out += j;
  if (hasBin) {
    putU32(out, static_cast<uint32_t>(d.size()));
    putU32(out, kBin);
    out += d;
  }
  return out;
}

uint64_t field(const nlohmann::json& o, const char* key, uint64_t dflt, const std::string& where) {
  if (!o.contains(key)) return dflt;
  const nlohmann::json& v = o[key];
  if (!v.is_number_unsigned()) throw AvatarFileError(where + ": \"" + key + "\" is not a non-negative integer");
  return v.get<uint64_t>();
}

// Decodes one compressed view into `dst` (count * stride bytes).
void decodeView(const nlohmann::json& ext, const std::string& src, uint8_t* dst, uint64_t count, uint64_t stride,
                const std::string& where) {
  const std::string mode = ext.value("mode", std::string()), filter = ext.value("filter", std::string("NONE"));
  const auto* in = reinterpret_cast<const unsigned char*>(src.data());
  int rc = -1;
  if (mode == "ATTRIBUTES") {
    if (stride == 0 || stride % 4 || stride > 256)
      throw AvatarFileError(where + ": ATTRIBUTES with byteStride " + std::to_string(stride));
    rc = meshopt_decodeVertexBuffer(dst, count, stride, in, src.size());
    if (rc == 0 && filter == "OCTAHEDRAL") {
      if (stride != 4 && stride != 8)
        throw AvatarFileError(where + ": OCTAHEDRAL filter with byteStride " + std::to_string(stride));
      meshopt_decodeFilterOct(dst, count, stride);
    } else if (rc == 0 && filter == "QUATERNION") {
      if (stride != 8) throw AvatarFileError(where + ": QUATERNION filter with byteStride " + std::to_string(stride));
      meshopt_decodeFilterQuat(dst, count, stride);
    } else if (rc == 0 && filter == "EXPONENTIAL") {
      meshopt_decodeFilterExp(dst, count, stride);
    } else if (filter != "NONE") {
      throw AvatarFileError(where + ": unknown meshopt filter \"" + filter + "\"");
    }
  } else if (mode == "TRIANGLES" || mode == "INDICES") {
    if (stride != 2 && stride != 4)
      throw AvatarFileError(where + ": " + mode + " with byteStride " + std::to_string(stride));
    if (mode == "TRIANGLES" && count % 3) throw AvatarFileError(where + ": TRIANGLES with a count not divisible by 3");
    rc = mode == "TRIANGLES" ? meshopt_decodeIndexBuffer(dst, count, stride, in, src.size())
                             : meshopt_decodeIndexSequence(dst, count, stride, in, src.size());
  } else {
    throw AvatarFileError(where + ": unknown meshopt mode \"" + mode + "\"");
  }
  if (rc != 0) throw AvatarFileError(where + ": meshopt data is corrupt (decoder error " + std::to_string(rc) + ")");
}

bool usesMeshopt(const nlohmann::json& j) {
  if (!j.contains("bufferViews") || !j["bufferViews"].is_array()) return false;
  for (const auto& v : j["bufferViews"])
    if (v.is_object() && v.contains("extensions") && v["extensions"].is_object() && v["extensions"].contains(kExt))
      return true;
  return false;
}

void dropExtensionName(nlohmann::json& j, const char* list) {
  if (!j.contains(list) || !j[list].is_array()) return;
  nlohmann::json kept = nlohmann::json::array();
  for (const auto& e : j[list])
    if (!(e.is_string() && e.get<std::string>() == kExt)) kept.push_back(e);
  j[list] = kept;
}

}  // namespace

bool isGlb(const std::string& bytes) { return bytes.size() >= 4 && u32(bytes, 0) == kMagic; }

std::string decodeMeshoptGlb(const std::string& glb, const std::string& name) {
  Glb g = splitGlb(glb, name);
  nlohmann::json j = nlohmann::json::parse(g.json, nullptr, false);
  if (j.is_discarded() || !j.is_object()) throw AvatarFileError(name + ": the glTF JSON chunk is not valid JSON");
  if (!usesMeshopt(j)) return glb;
  if (!j.contains("buffers") || !j["buffers"].is_array() || j["buffers"].empty())
    throw AvatarFileError(name + ": EXT_meshopt_compression views but no buffers");
  nlohmann::json& buffers = j["buffers"];
  // Buffer 0 is the BIN chunk; every fallback buffer gets a zeroed region after it.
  std::string out = g.bin;
  std::vector<int64_t> base(buffers.size(), -1), renumber(buffers.size(), -1);
  nlohmann::json kept = nlohmann::json::array();
  for (size_t b = 0; b < buffers.size(); ++b) {
    const nlohmann::json& buf = buffers[b];
    const std::string where = name + ": buffer " + std::to_string(b);
    if (!buf.is_object()) throw AvatarFileError(where + " is not an object");
    const bool fallback = buf.contains("extensions") && buf["extensions"].is_object() &&
                          buf["extensions"].contains(kExt) && !buf.contains("uri");
    if (b == 0 && (buf.contains("uri") || !g.hasBin))
      throw AvatarFileError(where + ": EXT_meshopt_compression is read only from the .glb's own binary chunk");
    if (b == 0 && field(buf, "byteLength", 0, where) > g.bin.size())
      throw AvatarFileError(where + ": byteLength past the end of the binary chunk");
    if (b > 0 && !fallback)
      throw AvatarFileError(where + ": a second buffer that is not a meshopt fallback (the avatar must be one file)");
    if (fallback) {
      const uint64_t len = field(buf, "byteLength", 0, where);
      if (out.size() + len > kMaxDecoded)
        throw AvatarFileError(where + ": decodes to more than " + std::to_string(kMaxDecoded >> 20) + " MB");
      while (out.size() % 16) out.push_back('\0');
      base[b] = static_cast<int64_t>(out.size());
      out.resize(out.size() + len, '\0');
      renumber[b] = 0;
    } else {
      base[b] = 0;
      renumber[b] = static_cast<int64_t>(kept.size());
      kept.push_back(buf);
    }
  }
  // Decode every compressed view and point every view on a fallback at buffer 0.
  size_t vi = 0;
  for (auto& v : j["bufferViews"]) {
    const std::string where = name + ": bufferView " + std::to_string(vi++);
    if (!v.is_object()) throw AvatarFileError(where + " is not an object");
    const uint64_t b = field(v, "buffer", UINT64_MAX, where);
    if (b >= buffers.size()) throw AvatarFileError(where + ": no buffer " + std::to_string(b));
    const uint64_t off = field(v, "byteOffset", 0, where), len = field(v, "byteLength", 0, where);
    const uint64_t bufLen = field(buffers[b], "byteLength", 0, where);
    if (off + len > bufLen) throw AvatarFileError(where + ": lies outside its buffer");
    const uint64_t at = static_cast<uint64_t>(base[b]) + off;
    if (v.contains("extensions") && v["extensions"].is_object() && v["extensions"].contains(kExt)) {
      const nlohmann::json& ext = v["extensions"][kExt];
      if (!ext.is_object()) throw AvatarFileError(where + ": its " + std::string(kExt) + " is not an object");
      const uint64_t src = field(ext, "buffer", UINT64_MAX, where), so = field(ext, "byteOffset", 0, where),
                     sl = field(ext, "byteLength", 0, where), count = field(ext, "count", 0, where),
                     stride = field(ext, "byteStride", 0, where);
      if (src != 0) throw AvatarFileError(where + ": compressed data outside the binary chunk");
      if (so + sl > g.bin.size()) throw AvatarFileError(where + ": compressed data past the end of the binary chunk");
      if (count > kMaxDecoded || stride > 256 || count * stride > len)
        throw AvatarFileError(where + ": " + std::to_string(count) + " × " + std::to_string(stride) +
                              " bytes do not fit its byteLength " + std::to_string(len));
      decodeView(ext, g.bin.substr(static_cast<size_t>(so), static_cast<size_t>(sl)),
                 reinterpret_cast<uint8_t*>(out.data()) + at, count, stride, where);
      v["extensions"].erase(kExt);
      if (v["extensions"].empty()) v.erase("extensions");
    }
    v["buffer"] = renumber[b];
    v["byteOffset"] = at;
  }
  kept[0]["byteLength"] = out.size();
  j["buffers"] = kept;
  dropExtensionName(j, "extensionsUsed");
  dropExtensionName(j, "extensionsRequired");
  return joinGlb(j.dump(), out, true);
}

}  // namespace eriface
