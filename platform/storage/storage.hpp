// Every file the program writes goes through one durable atomic write: the bytes go to a
// new, uniquely named temporary file in the same folder (created exclusively, so a symlink
// or a file planted there is never written through, and two writers never share one), are
// fsynced, renamed over the target (which replaces a symlink there instead of following it),
// and the folder is fsynced so the rename itself survives a power cut. A crash at any
// moment leaves the old file or the new one, never a mixture.
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>

#include "eri/calibration_file.hpp"
#include "eri/model.hpp"

namespace eriface {

class StorageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Creates the folder when it is missing. `mode`: the new file's permissions. Throws
// StorageError naming the file and the system's reason. `durable` false leaves out the
// fsyncs (still atomic to readers): for a file replaced every few seconds whose loss in a
// power cut costs nothing (the metrics), so that an SD card is not written through each time.
void writeFileAtomically(const std::string& path, std::string_view bytes, unsigned mode = 0644, bool durable = true);

// The model (.erim), durably. Throws ModelError naming the file.
void writeModelFile(const std::string& path, const EriModel& m);

// The calibration record in the state directory. Saving throws CalibrationFileError;
// loading throws it naming the file and what is wrong (missing, not a regular file, too
// large, truncated, bad magic/version/CRC, a geometry other than the model's).
void saveCalibration(const std::string& path, const NeutralRecord& r);
NeutralRecord loadCalibration(const std::string& path, const CanonicalGeometry& expected);

}  // namespace eriface
