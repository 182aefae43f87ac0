// The tests' view of the allocation counter (core/util/alloc_count.hpp): allocations
// between a scope's construction and count().
#pragma once

#include <cstddef>

#include "util/alloc_count.hpp"

namespace eriface::test {

// Allocations since the program started (all threads).
inline size_t allocationCount() { return static_cast<size_t>(heapAllocations()); }

class AllocationScope {
 public:
  AllocationScope() : start_(allocationCount()) {}
  size_t count() const { return allocationCount() - start_; }

 private:
  size_t start_;
};

}  // namespace eriface::test
