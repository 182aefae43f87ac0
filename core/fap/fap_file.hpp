// Reader and writer of the MPEG-4 FAP text format (.fap).
#pragma once

#include <iosfwd>
#include <stdexcept>
#include <string>

#include "fap/fap_frame.hpp"

namespace eriface {

// A malformed .fap file; what() names the file, the line and what was expected.
class FapFormatError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Reads a whole .fap stream. `source` names it in error messages.
// Format: '#' comments; header "<version> <name> <fps> <frames>"; then per frame a mask line
// of at least 68 tokens (0/1; extra tokens must be 0) and a value line "<frame> <values>",
// one value per masked FAP in FAP order, FAP 1 taking 4 tokens and FAP 2 taking 6.
FapSequence readFap(std::istream& in, const std::string& source);
FapSequence readFapFile(const std::string& path);

// Writes the sequence; FAPs not in a frame's mask are not written. Values are rounded to
// integers as the format requires.
void writeFap(std::ostream& out, const FapSequence& seq);
// The text of a .fap file (written durably by storage/storage.hpp).
std::string formatFap(const FapSequence& seq);

}  // namespace eriface
