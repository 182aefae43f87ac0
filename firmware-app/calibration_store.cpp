#include "calibration_store.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "util/crc32.hpp"

namespace eriface {

namespace {

constexpr char kMagic[4] = {'E', 'R', 'I', 'C'};
constexpr uint32_t kVersion = 2;  // 1: no mouth patch (still read)

template <class T>
void put(std::string& b, T v) {
  b.append(reinterpret_cast<const char*>(&v), sizeof v);
}

template <class T>
T get(const std::string& b, size_t& off) {
  T v;
  std::memcpy(&v, b.data() + off, sizeof v);
  off += sizeof v;
  return v;
}

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw CalibrationFileError(path + ": " + what);
}

void writeAll(int fd, const std::string& data, const std::string& path) {
  size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = ::write(fd, data.data() + done, data.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) fail(path, std::string("write failed: ") + std::strerror(errno));
    done += static_cast<size_t>(n);
  }
}

}  // namespace

void saveCalibration(const std::string& path, const NeutralRecord& r) {
  std::string b;
  b.append(kMagic, 4);
  put<uint32_t>(b, kVersion);
  put<uint32_t>(b, static_cast<uint32_t>(r.geometry.width));
  put<uint32_t>(b, static_cast<uint32_t>(r.geometry.height));
  put<uint32_t>(b, static_cast<uint32_t>(r.frames));
  put<float>(b, r.meanLevel);
  for (uint16_t v : r.meanQ8) put<uint16_t>(b, v);
  put<uint32_t>(b, static_cast<uint32_t>(r.flowReference.size()));
  b.append(reinterpret_cast<const char*>(r.flowReference.data()), r.flowReference.size());
  put<uint32_t>(b, crc32(b));

  const std::filesystem::path p(path);
  const std::filesystem::path dir = p.has_parent_path() ? p.parent_path() : std::filesystem::path(".");
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  const std::string tmp = (dir / (p.filename().string() + ".tmp")).string();
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0640);
  if (fd < 0) fail(tmp, std::string("cannot create: ") + std::strerror(errno) + " (is the state directory writable?)");
  try {
    writeAll(fd, b, tmp);
    if (::fsync(fd) != 0) fail(tmp, std::string("fsync failed: ") + std::strerror(errno));
  } catch (...) {
    ::close(fd);
    ::unlink(tmp.c_str());
    throw;
  }
  ::close(fd);
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    fail(path, std::string("cannot replace: ") + std::strerror(e));
  }
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);  // the rename itself is durable once the folder is
    ::close(dfd);
  }
}

NeutralRecord loadCalibration(const std::string& path, const CanonicalGeometry& g) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, "no calibration yet (press the calibration button with a neutral face)");
  const std::string b((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  constexpr size_t kHeader = 4 + 4 * 4 + 4;
  if (b.size() < kHeader + 4) fail(path, "truncated (" + std::to_string(b.size()) + " bytes)");
  if (std::memcmp(b.data(), kMagic, 4) != 0) fail(path, "wrong magic: not an eriface calibration file");
  size_t off = 4;
  const uint32_t version = get<uint32_t>(b, off);
  if (version != kVersion && version != 1)
    fail(path, "format version " + std::to_string(version) + ", this build reads versions 1 and " + std::to_string(kVersion) +
                   "; calibrate again");
  const uint32_t w = get<uint32_t>(b, off), h = get<uint32_t>(b, off), frames = get<uint32_t>(b, off);
  const float level = get<float>(b, off);
  if (w > 1024 || h > 1024) fail(path, "implausible size " + std::to_string(w) + "x" + std::to_string(h));
  size_t patch = 0;
  const size_t patchAt = kHeader + static_cast<size_t>(w) * h * 2;
  if (version >= 2) {
    if (b.size() < patchAt + 8) fail(path, "truncated (" + std::to_string(b.size()) + " bytes)");
    size_t o = patchAt;
    patch = get<uint32_t>(b, o);
    if (patch > 1u << 20) fail(path, "implausible mouth patch of " + std::to_string(patch) + " bytes");
  }
  const size_t need = patchAt + (version >= 2 ? 4 + patch : 0) + 4;
  if (b.size() != need)
    fail(path, "truncated or padded: " + std::to_string(b.size()) + " bytes, expected " + std::to_string(need));
  size_t crcOff = need - 4;
  uint32_t stored;
  std::memcpy(&stored, b.data() + crcOff, 4);
  if (crc32(std::string_view(b.data(), crcOff)) != stored) fail(path, "CRC mismatch: the file is corrupt; calibrate again");
  if (static_cast<int>(w) != g.width || static_cast<int>(h) != g.height)
    fail(path, "made for a " + std::to_string(w) + "x" + std::to_string(h) + " canonical face, the model uses " +
                   std::to_string(g.width) + "x" + std::to_string(g.height) + "; calibrate again");
  NeutralRecord r;
  r.geometry = g;
  r.frames = static_cast<int>(frames);
  r.meanLevel = level;
  r.meanQ8.resize(static_cast<size_t>(w) * h);
  for (auto& v : r.meanQ8) v = get<uint16_t>(b, off);
  if (version >= 2) {
    off += 4;
    r.flowReference.assign(b.begin() + static_cast<std::ptrdiff_t>(off), b.begin() + static_cast<std::ptrdiff_t>(off + patch));
  }
  return r;
}

}  // namespace eriface
