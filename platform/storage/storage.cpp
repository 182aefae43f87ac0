#include "storage/storage.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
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

// A writer killed between mkostemp and rename (a power cut) leaves its temporary behind.
// Those of this file older than a minute are removed after a save: a temporary that
// young may be another writer's in progress (two instances sharing a folder).
void removeStaleTemporaries(const std::filesystem::path& dir, const std::string& prefix) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const auto now = fs::file_time_type::clock::now();
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string n = it->path().filename().string();
    if (n.size() != prefix.size() + 6 || n.compare(0, prefix.size(), prefix) != 0) continue;
    std::error_code e2;
    if (!it->is_regular_file(e2) || it->is_symlink(e2)) continue;
    const auto t = fs::last_write_time(it->path(), e2);
    if (!e2 && now - t > std::chrono::minutes(1)) fs::remove(it->path(), e2);
  }
}

}  // namespace

void writeFileAtomically(const std::string& path, std::string_view bytes, unsigned mode, bool durable) {
  namespace fs = std::filesystem;
  const fs::path p(path);
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  std::error_code ec;
  fs::create_directories(dir, ec);
  // mkostemp opens with O_CREAT | O_EXCL: a name that exists (a planted symlink among
  // them) is never opened, and each writer gets a name of its own: .NAME.XXXXXX.
  std::string name = p.filename().string();
  name.insert(name.begin(), '.');
  name += ".XXXXXX";
  std::string tmp = (dir / name).string();
  const int fd = ::mkostemp(tmp.data(), O_CLOEXEC);
  if (fd < 0) fail(path, "cannot create a temporary file in " + dir.string() + " (is the folder writable?)");
  try {
    if (::fchmod(fd, static_cast<mode_t>(mode)) != 0) fail(tmp, "cannot set its permissions");
    writeAll(fd, bytes, tmp);
    if (durable && ::fsync(fd) != 0) fail(tmp, "fsync failed");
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
  const int dfd = durable ? ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC) : -1;
  if (dfd >= 0) {
    ::fsync(dfd);  // the rename itself is durable once the folder is
    ::close(dfd);
  }
  removeStaleTemporaries(dir, name.substr(0, name.size() - 6));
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
