// The fuzz targets' reader of their input: values taken from the front of the bytes, 0
// once they run out (so that every input, however short, is a whole case).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

namespace eriface::fuzz {

struct Bytes {
  const uint8_t* p;
  size_t n;
  uint8_t u8() {
    if (n == 0) return 0;
    --n;
    return *p++;
  }
  int i8() { return static_cast<int8_t>(u8()); }
  uint16_t u16() { return static_cast<uint16_t>(u8() << 8 | u8()); }
  uint32_t u32() { return static_cast<uint32_t>(u16()) << 16 | u16(); }
  int32_t i32() { return static_cast<int32_t>(u32()); }
  float f32() {
    const uint32_t v = u32();
    float f;
    std::memcpy(&f, &v, sizeof f);
    return f;
  }
};

}  // namespace eriface::fuzz
