// Errors the eriface program maps to exit codes: 2 for usage or bad input, 1 for runtime.
#pragma once

#include <stdexcept>

namespace eriface {

class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace eriface
