// The calibration file (`<state_dir>/calibration.eric`): the averaged neutral face in the
// canonical frame and, when the model measures flow, the neutral mouth patch. Format "ERIC"
// version 2 in the project's codec (util/codec.hpp), little-endian: magic, version, width,
// height, frames, mean level (float), width*height Q8.8 grey values (uint16), the patch's
// byte count (uint32, 0: none) and its bytes, CRC-32 of all before it. Version 1 (no
// patch field) is still read. Saving it durably is storage/storage.hpp's saveCalibration.
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>

#include "eri/eri.hpp"

namespace eriface {

class CalibrationFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr const char* kCalibrationFileName = "calibration.eric";
// A 1024x1024 canonical face and a 1 MiB mouth patch at most, with room for the header.
inline constexpr size_t kMaxCalibrationBytes = (size_t{1024} * 1024 * 2) + (size_t{1} << 20) + 64;

std::string encodeCalibration(const NeutralRecord& r);
// Throws CalibrationFileError naming `source` and what is wrong (truncated, bad magic,
// version or CRC, a geometry other than the model's).
NeutralRecord decodeCalibration(std::string_view bytes, const CanonicalGeometry& expected, const std::string& source);

}  // namespace eriface
