// libFuzzer: the .fap reader on arbitrary text. Bad input must end in FapFormatError, never
// in a crash, a hang or a runaway allocation.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "fap/fap_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    (void)eriface::readFap(in, "fuzz.fap");
  } catch (const eriface::FapFormatError&) {
  }
  return 0;
}
