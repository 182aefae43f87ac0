// The project's one binary codec, for every file it writes (the .erim model, the .eric
// calibration): little-endian values appended to a byte string and read back with bounds
// checks, sized arrays as a u32 count then the raw values, and a CRC-32 of everything
// before it at the end. The targets (x86_64, arm64, armhf) are little-endian, so a value
// is its bytes in memory.
#pragma once

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "util/crc32.hpp"

namespace eriface {

// What a reader found wrong, and where (byte offset); each file format turns it into its
// own error, naming the file.
class DecodeError : public std::runtime_error {
 public:
  DecodeError(const std::string& what, size_t at) : std::runtime_error(what), at_(at) {}
  size_t at() const { return at_; }

 private:
  size_t at_;
};

class ByteWriter {
 public:
  void bytes(const void* p, size_t n) { buf_.append(static_cast<const char*>(p), n); }
  template <class T>
  void put(T v) {
    static_assert(std::is_trivially_copyable_v<T>);
    bytes(&v, sizeof v);
  }
  template <class T>
  void vec(const std::vector<T>& v) {
    put<uint32_t>(static_cast<uint32_t>(v.size()));
    if (!v.empty()) bytes(v.data(), v.size() * sizeof(T));
  }
  void str(const std::string& s) {
    put<uint32_t>(static_cast<uint32_t>(s.size()));
    buf_.append(s);
  }
  // Appends the CRC-32 of all bytes so far and hands the buffer over.
  std::string finish() {
    put<uint32_t>(crc32(buf_));
    return std::move(buf_);
  }

 private:
  std::string buf_;
};

class ByteReader {
 public:
  // Reads `buf` from `pos` (the bytes must outlive the reader).
  explicit ByteReader(std::string_view buf, size_t pos = 0) : buf_(buf), pos_(pos) {}
  [[noreturn]] void fail(const std::string& what) const { throw DecodeError(what, pos_); }
  template <class T>
  T get() {
    static_assert(std::is_trivially_copyable_v<T>);
    need(sizeof(T), "unexpected end of file");
    T v;
    std::memcpy(&v, buf_.data() + pos_, sizeof v);
    pos_ += sizeof v;
    return v;
  }
  // A u32 count then the values; `expect` (SIZE_MAX: any) is the count the format requires.
  template <class T>
  std::vector<T> vec(size_t expect, const char* what) {
    const uint32_t n = get<uint32_t>();
    if (expect != SIZE_MAX && n != expect)
      fail(std::string(what) + ": " + std::to_string(n) + " entries, expected " + std::to_string(expect));
    need(static_cast<size_t>(n) * sizeof(T), (std::string(what) + ": unexpected end of file").c_str());
    std::vector<T> v(n);
    if (n > 0) std::memcpy(v.data(), buf_.data() + pos_, n * sizeof(T));
    pos_ += n * sizeof(T);
    return v;
  }
  std::string str() {
    const uint32_t n = get<uint32_t>();
    need(n, "unexpected end of file in a string");
    std::string s(buf_.substr(pos_, n));
    pos_ += n;
    return s;
  }
  // `n` raw bytes.
  std::string_view bytes(size_t n, const char* what) {
    need(n, what);
    const std::string_view s = buf_.substr(pos_, n);
    pos_ += n;
    return s;
  }
  size_t pos() const { return pos_; }
  size_t remaining() const { return buf_.size() - pos_; }

 private:
  void need(size_t n, const char* what) const {
    if (n > buf_.size() - pos_) fail(what);
  }
  std::string_view buf_;
  size_t pos_;
};

// True when the last four bytes of `file` are the CRC-32 of the bytes before them.
inline bool crcMatches(std::string_view file, uint32_t* stored = nullptr, uint32_t* actual = nullptr) {
  if (file.size() < 4) return false;
  uint32_t s = 0;
  std::memcpy(&s, file.data() + file.size() - 4, 4);
  const uint32_t a = crc32(file.substr(0, file.size() - 4));
  if (stored) *stored = s;
  if (actual) *actual = a;
  return s == a;
}

}  // namespace eriface
