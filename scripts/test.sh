#!/usr/bin/env bash
# Set-up command (b): installs the Debian packages, builds and runs every test in the
# "default" and "asan" (AddressSanitizer + UndefinedBehaviorSanitizer) presets, and core
# with the lock-free pipeline parts under "tsan" (ThreadSanitizer).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
./scripts/fetch-test-images.sh
for preset in default asan tsan; do
  echo "== preset $preset =="
  cmake --preset "$preset"
  cmake --build --preset "$preset"
  ctest --preset "$preset"
done
