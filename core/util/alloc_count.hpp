// The one allocation counter: global operator new is replaced (library eriface_alloc_count,
// linked into the programs and the tests), so `eriface run` can report how many heap
// allocations its frame threads made after warm-up and the tests can assert none on a
// per-frame path. Allocations that C libraries make with malloc (Mesa, FFmpeg inside
// OpenCV) are not seen here.
#pragma once

#include <cstdint>

namespace eriface {
uint64_t heapAllocations();        // all threads
uint64_t threadHeapAllocations();  // the calling thread's
}  // namespace eriface
