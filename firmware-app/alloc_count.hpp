// The program counts its own C++ heap allocations (global operator new is replaced), so
// that `eriface run` can report how many happened after warm-up. Allocations that C
// libraries make with malloc (Mesa, FFmpeg inside OpenCV) are not seen here.
#pragma once

#include <cstdint>

namespace eriface {
uint64_t heapAllocations();        // all threads
uint64_t threadHeapAllocations();  // the calling thread's
}
