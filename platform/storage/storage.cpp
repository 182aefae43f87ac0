#include "storage/storage.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "util/read_file.hpp"

namespace eriface {

namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw StorageError(path + ": " + what + ": " + std::strerror(errno));
}

void writeAll(int fd, std::string_view data, const std::string& path) {
  size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = ::write(fd, data.data() + done, data.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) fail(path, "write failed");
    done += static_cast<size_t>(n);
  }
}

}  // namespace

void writeFileAtomically(const std::string& path, std::string_view bytes, unsigned mode) {
  namespace fs = std::filesystem;
  const fs::path p(path);
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  std::error_code ec;
  fs::create_directories(dir, ec);
  // mkostemp opens with O_CREAT | O_EXCL: a name that exists (a planted symlink among
  // them) is never opened, and each writer gets a name of its own.
  std::string name = p.filename().string();
  name.insert(name.begin(), '.');
  name += ".XXXXXX";
  std::string tmp = (dir / name).string();
  const int fd = ::mkostemp(tmp.data(), O_CLOEXEC);
  if (fd < 0) fail(path, "cannot create a temporary file in " + dir.string() + " (is the folder writable?)");
  try {
    if (::fchmod(fd, static_cast<mode_t>(mode)) != 0) fail(tmp, "cannot set its permissions");
    writeAll(fd, bytes, tmp);
    if (::fsync(fd) != 0) fail(tmp, "fsync failed");
  } catch (...) {
    ::close(fd);
    ::unlink(tmp.c_str());
    throw;
  }
  if (::close(fd) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    errno = e;
    fail(tmp, "close failed");
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    errno = e;
    fail(path, "cannot replace the file");
  }
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);  // the rename itself is durable once the folder is
    ::close(dfd);
  }
}

void writeModelFile(const std::string& path, const EriModel& m) {
  try {
    writeFileAtomically(path, encodeModel(m));
  } catch (const StorageError& e) {
    throw ModelError(e.what());
  }
}

void saveCalibration(const std::string& path, const NeutralRecord& r) {
  try {
    writeFileAtomically(path, encodeCalibration(r), 0640);
  } catch (const StorageError& e) {
    throw CalibrationFileError(e.what());
  }
}

NeutralRecord loadCalibration(const std::string& path, const CanonicalGeometry& g) {
  std::string bytes;
  try {
    bytes = readFileCapped(path, kMaxCalibrationBytes, "calibration");
  } catch (const FileReadError& e) {
    if (e.kind() == FileReadError::Kind::Missing)
      throw CalibrationFileError(path + ": no calibration yet (press the calibration button with a neutral face)");
    throw CalibrationFileError(e.what());
  }
  return decodeCalibration(bytes, g, path);
}

}  // namespace eriface
