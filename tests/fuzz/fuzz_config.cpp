// libFuzzer: the TOML config (toml++ parses; ours checks every key, type and range).
#include <cstddef>
#include <cstdint>
#include <string>

#include "cli_error.hpp"
#include "config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    (void)eriface::parseConfig(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.toml");
  } catch (const eriface::UsageError&) {
  }
  return 0;
}
