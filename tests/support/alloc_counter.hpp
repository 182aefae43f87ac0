// Counts heap allocations made by the test process (global operator new is replaced).
#pragma once

#include <cstddef>

namespace eriface::test {

// Allocations since the program started.
size_t allocationCount();

// Counts allocations between construction and count().
class AllocationScope {
 public:
  AllocationScope() : start_(allocationCount()) {}
  size_t count() const { return allocationCount() - start_; }

 private:
  size_t start_;
};

}  // namespace eriface::test
