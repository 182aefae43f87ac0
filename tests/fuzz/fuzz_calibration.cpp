// libFuzzer: the calibration file decoder (the neutral face the kiosk saved), with its CRC
// recomputed so the mutations reach the fields.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

#include "eri/calibration_file.hpp"
#include "util/codec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string bytes(reinterpret_cast<const char*>(data), size);
  if (bytes.size() >= 12) {
    const uint32_t crc = eriface::crc32(std::string_view(bytes).substr(0, bytes.size() - 4));
    std::memcpy(bytes.data() + bytes.size() - 4, &crc, 4);
  }
  try {
    (void)eriface::decodeCalibration(bytes, eriface::CanonicalGeometry{}, "fuzz.eric");
  } catch (const eriface::CalibrationFileError&) {
  }
  return 0;
}
