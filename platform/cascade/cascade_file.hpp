// Reads an OpenCV LBP cascade (XML or YAML, the format opencv_traincascade writes) into
// the flat arrays core/detect evaluates. OpenCV's FileStorage does the parsing; this
// checks that the file is an LBP boosted-stump cascade and says what is wrong if not.
#pragma once

#include <string>

#include "detect/lbp_detector.hpp"

namespace eriface {

// The cascade Debian's opencv-data ships and the program uses by default.
inline constexpr const char* kDefaultFaceCascade = "/usr/share/opencv4/lbpcascades/lbpcascade_frontalface_improved.xml";

// Larger files are refused before they are read.
inline constexpr unsigned long kMaxCascadeBytes = 16ul << 20;

// OpenCV's parser in a child process, so that a file it crashes on is an error and not a
// crash of the program (cascade_file.cpp says why). The child is forked at the first check
// (and again after one crashed) and serves every check until the checker ends: a caller
// that parses many files (the fuzzer) keeps one, and each file costs a round trip on a
// socket instead of a fork. Make it before the process starts threads; one thread uses it.
class CascadeChecker {
 public:
  // `cpuLimitSeconds` of the child's CPU time per file (the program's 5 s: cascade_file.cpp
  // says why); the fuzzer gives less, so that a file OpenCV's parser loops on costs it a
  // fraction of a second instead of five.
  explicit CascadeChecker(double cpuLimitSeconds = 5.0) : cpuLimitS_(cpuLimitSeconds) {}
  ~CascadeChecker();
  CascadeChecker(const CascadeChecker&) = delete;
  CascadeChecker& operator=(const CascadeChecker&) = delete;
  // Throws CascadeError naming `path` when OpenCV's parser refuses the text, or crashes,
  // spins or stalls on it.
  void check(const std::string& text, const std::string& path);
  // Whether the last check was stopped at the CPU limit (the fuzzer keeps no such file).
  bool lastHitCpuLimit() const { return lastHitCpuLimit_; }

 private:
  int stop();  // ends the child; its wait status
  double cpuLimitS_;
  bool lastHitCpuLimit_ = false;
  int pid_ = -1, fd_ = -1;
};

// Throws CascadeError naming the file and the problem.
LbpCascade loadLbpCascade(const std::string& path);
// The same for a file's contents (`path` names it in the errors), checked first by a
// CascadeChecker of its own (or `checker`); call them before the process starts threads.
LbpCascade parseLbpCascade(const std::string& text, const std::string& path);
LbpCascade parseLbpCascade(const std::string& text, const std::string& path, CascadeChecker& checker);

}  // namespace eriface
