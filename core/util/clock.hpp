// The pipeline's clock: CLOCK_MONOTONIC in nanoseconds (what V4L2 and libcamera stamp their
// buffers with, and what the kiosk VM test's feeder logs). std::chrono::steady_clock is that
// clock on Linux with libstdc++, so core stays free of system calls.
#pragma once

#include <chrono>
#include <cstdint>

namespace eriface {

inline int64_t monotonicNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace eriface
