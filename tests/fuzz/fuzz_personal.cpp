// libFuzzer: the personal model decoder (what enrollment saved in the state directory), with
// its CRC recomputed so the mutations reach the fields; a file it accepts is then applied to
// a small generic model, as the kiosk does at start-up.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "eri/personal.hpp"
#include "tiny_model.hpp"
#include "util/codec.hpp"

namespace {

const eriface::EriModel& generic() {
  static const eriface::EriModel m = eriface::modelOfFaps({3, 12, 19}, 8);
  return m;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string bytes(reinterpret_cast<const char*>(data), size);
  if (bytes.size() >= 12) {
    const uint32_t crc = eriface::crc32(std::string_view(bytes).substr(0, bytes.size() - 4));
    std::memcpy(bytes.data() + bytes.size() - 4, &crc, 4);
  }
  try {
    eriface::PersonalModel p = eriface::decodePersonal(bytes, "fuzz.erip");
    static const uint32_t key = eriface::personalModelKey(generic());
    p.modelKey = key;
    eriface::PersonalApplier a(generic(), p);
    std::vector<int16_t> features(8, -32768);
    std::vector<float> faps = {8000.0f, -8000.0f, 1e30f};
    a.apply(features, faps);
  } catch (const eriface::PersonalModelError&) {
  }
  return 0;
}
