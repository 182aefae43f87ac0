// libFuzzer: a cascade file's bytes as the program reads them (parseLbpCascade: OpenCV's
// FileStorage parses the XML, YAML or JSON, then the checks of an LBP boosted-stump
// cascade). Whatever it accepts builds a detector that scans a frame. A finding is a crash,
// an OpenCV error that escapes as anything but a CascadeError, or undefined behaviour in
// the project's code. (OpenCV itself is Debian's build, not instrumented: this finds what
// its parser does to the program, not every fault inside it.)
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "cascade/cascade_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace eriface;
  const std::string text(reinterpret_cast<const char*>(data), size);
  // One checking child for the whole run (forked again after a crash): a fork per input
  // held the target at 45 executions a second. A file OpenCV's YAML parser loops on gets
  // 0.05 s of the child's CPU (the program's 5 s held the grown corpus at 12 a second).
  static CascadeChecker checker(0.05);
  try {
    const LbpCascade c = parseLbpCascade(text, "fuzz.xml", checker);
    const int w = 64, h = 48;
    std::vector<uint8_t> pixels(static_cast<size_t>(w) * h);
    for (size_t i = 0; i < pixels.size(); ++i) pixels[i] = static_cast<uint8_t>(i * 37 + i / 64 * 11);
    LbpDetector d(c, w, h, DetectParams{});
    (void)d.detect(GreyView{pixels.data(), w, h, w});
  } catch (const CascadeError&) {
    // A file the parser loops on is not kept in the corpus (-1): its mutants loop too, and
    // the grown corpus then spent most of its time in them (kept once, as a regression).
    if (checker.lastHitCpuLimit()) return -1;
  }
  return 0;
}
