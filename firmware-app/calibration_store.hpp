// The calibration record on disk (the state directory): the averaged neutral face in the
// canonical frame, and the neutral mouth patch when the model measures flow. Format "ERIC"
// v2, little-endian: magic, version, width, height, frames, mean level (float),
// width*height Q8.8 grey values (uint16), the patch's byte count (uint32, 0: none) and its
// bytes, CRC-32 of all before it. Version 1 (no patch field) is still read.
// Saved atomically: a temporary file in the same folder, fsync, rename over the old one,
// fsync of the folder; a crash at any moment leaves the old record or the new one.
#pragma once

#include <stdexcept>
#include <string>

#include "eri/eri.hpp"

namespace eriface {

class CalibrationFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr const char* kCalibrationFileName = "calibration.eric";

void saveCalibration(const std::string& path, const NeutralRecord& r);
// Throws CalibrationFileError naming the file and what is wrong (missing, truncated, bad
// magic/version/CRC, a geometry other than the model's).
NeutralRecord loadCalibration(const std::string& path, const CanonicalGeometry& expected);

}  // namespace eriface
