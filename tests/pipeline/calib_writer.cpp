// Test helper: saves two different calibrations alternately (B first), as fast as it can,
// until it is killed. The kill test checks that whatever moment the SIGKILL lands, the file on disk is
// one of the two, intact.
#include <cstdio>
#include <cstdlib>

#include "storage/storage.hpp"

using namespace eriface;

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  CanonicalGeometry g;
  NeutralRecord a, b;
  for (NeutralRecord* r : {&a, &b}) {
    r->geometry = g;
    r->frames = r == &a ? 24 : 30;
    r->meanQ8.assign(static_cast<size_t>(g.width * g.height), r == &a ? 100 * 256 : 150 * 256);
    r->meanLevel = r == &a ? 100.f : 150.f;
    r->flowReference.assign(72 * 52, r == &a ? 100 : 150);  // the neutral mouth patch
  }
  // Tell the test we are saving now (it kills us only after this byte).
  std::fputc('!', stdout);
  std::fflush(stdout);
  for (unsigned i = 0;; ++i) saveCalibration(argv[1], (i & 1) ? a : b);
}
