// Reading a whole input file (model, calibration, config) safely: it must be a regular
// file (or a symlink to one) no larger than the caller's cap, checked before anything is
// read, so that a directory, a device such as /dev/zero, a FIFO or a runaway file is a
// clear error instead of a hang or an exhausted memory.
#pragma once

#include <cstddef>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>

namespace eriface {

class FileReadError : public std::runtime_error {
 public:
  enum class Kind { Missing, NotRegular, TooLarge, ReadFailed };
  FileReadError(Kind k, const std::string& what) : std::runtime_error(what), kind_(k) {}
  Kind kind() const { return kind_; }

 private:
  Kind kind_;
};

// `what` names the kind of file in the messages ("model", "calibration", "config").
inline std::string readFileCapped(const std::string& path, size_t maxBytes, const char* what) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw FileReadError(FileReadError::Kind::Missing, path + ": no such file");
  if (!fs::is_regular_file(st))
    throw FileReadError(FileReadError::Kind::NotRegular,
                        path + ": not a regular file (" +
                            (fs::is_directory(st) ? "a directory" : "a device, socket or pipe") + "); give the " +
                            what + " file itself");
  const uintmax_t size = fs::file_size(path, ec);
  if (ec) throw FileReadError(FileReadError::Kind::ReadFailed, path + ": cannot read its size: " + ec.message());
  if (size > maxBytes)
    throw FileReadError(FileReadError::Kind::TooLarge, path + ": " + std::to_string(size) + " bytes, more than a " +
                                                           what + " file can be (" + std::to_string(maxBytes) + ")");
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw FileReadError(FileReadError::Kind::ReadFailed, path + ": cannot open the " + std::string(what) + " file");
  std::string bytes;
  bytes.reserve(static_cast<size_t>(size));
  bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  if (in.bad()) throw FileReadError(FileReadError::Kind::ReadFailed, path + ": read failed");
  // The file may have grown since its size was read; the cap still holds.
  if (bytes.size() > maxBytes)
    throw FileReadError(FileReadError::Kind::TooLarge,
                        path + ": grew past " + std::to_string(maxBytes) + " bytes while read");
  return bytes;
}

}  // namespace eriface
