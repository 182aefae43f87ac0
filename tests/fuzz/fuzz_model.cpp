// libFuzzer: the .erim model decoder. The CRC would turn away almost every mutation before
// the decoder proper, so the target recomputes it: the fuzzer then explores the fields behind
// it (the file a careless writer could produce). A model that decodes must also run: one
// inference on a mid-grey input, every output finite.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "eri/engine.hpp"
#include "eri/model.hpp"
#include "util/codec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string bytes(reinterpret_cast<const char*>(data), size);
  if (bytes.size() >= 12) {
    const uint32_t crc = eriface::crc32(std::string_view(bytes).substr(0, bytes.size() - 4));
    std::memcpy(bytes.data() + bytes.size() - 4, &crc, 4);
  }
  eriface::EriModel m;
  try {
    m = eriface::decodeModel(bytes, "fuzz.erim");
  } catch (const eriface::ModelError&) {
    return 0;
  }
  eriface::EriEngine engine(m);
  std::vector<int16_t> input(m.inputSize(), 4096);
  std::vector<float> faps(m.faps().size());
  engine.estimate(input, faps);
  for (float f : faps)
    if (!std::isfinite(f)) __builtin_trap();
  return 0;
}
