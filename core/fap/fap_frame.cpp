// FAPU from the neutral face's feature points.
#include "fap/fap_frame.hpp"

#include <stdexcept>
#include <string>

namespace eriface {

Fapu computeFapu(const FapuPoints& p) {
  const float irisd0 = p.p3_1.y - p.p3_3.y;
  const float es0 = p.p3_5.x - p.p3_6.x;
  const float ens0 = p.p3_5.y - p.p9_15.y;
  const float mns0 = p.p9_15.y - p.p2_2.y;
  const float mw0 = p.p8_3.x - p.p8_4.x;
  auto check = [](float v, const char* what) {
    if (!(v > 0.0f))
      throw std::invalid_argument(std::string("FAPU: ") + what + " is " + std::to_string(v) +
                                  " on the neutral face; it must be positive");
  };
  check(irisd0, "IRISD0 (3.1.y - 3.3.y)");
  check(es0, "ES0 (3.5.x - 3.6.x)");
  check(ens0, "ENS0 (3.5.y - 9.15.y)");
  check(mns0, "MNS0 (9.15.y - 2.2.y)");
  check(mw0, "MW0 (8.3.x - 8.4.x)");
  Fapu f;
  f.irisd = irisd0 / 1024.0f;
  f.es = es0 / 1024.0f;
  f.ens = ens0 / 1024.0f;
  f.mns = mns0 / 1024.0f;
  f.mw = mw0 / 1024.0f;
  f.au = 1e-5f;
  return f;
}

}  // namespace eriface
