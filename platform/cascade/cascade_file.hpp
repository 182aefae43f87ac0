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

// Throws CascadeError naming the file and the problem.
LbpCascade loadLbpCascade(const std::string& path);
// The same for a file's contents (`path` names it in the errors). OpenCV's parser runs in
// a child process first, so that a file it crashes on is a CascadeError here; call them
// before the process starts threads (the child is forked).
LbpCascade parseLbpCascade(const std::string& text, const std::string& path);

}  // namespace eriface
