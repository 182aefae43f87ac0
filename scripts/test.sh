#!/usr/bin/env bash
# Set-up command (b): installs the Debian packages, builds and runs every test in the
# "default" and "asan" (AddressSanitizer + UndefinedBehaviorSanitizer) presets, core with
# the lock-free pipeline parts under "tsan" (ThreadSanitizer), and core's tests cross-built
# for arm64 and armhf under qemu-user ("aarch64", "armhf": the digest test among them);
# then the amd64 Debian package is built and tested (tests/deb/test-package.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
./scripts/install-cross-deps.sh arm64 armhf
./scripts/fetch-test-images.sh
for preset in default asan tsan aarch64 armhf; do
  echo "== preset $preset =="
  cmake --preset "$preset"
  cmake --build --preset "$preset"
  ctest --preset "$preset"
done
# The Debian package: built, lintian-clean, and installed, upgraded, removed and purged in a
# throwaway Debian 12 root (needs root for the chroot; the root is cached in build/).
echo "== Debian package =="
ERIFACE_PACKAGE_VERSION=0.1.0+test1 ./scripts/build-deb.sh amd64
ERIFACE_PACKAGE_VERSION=0.1.0+test2 ./scripts/build-deb.sh amd64
tests/deb/test-package.sh build/eriface_0.1.0+test1_amd64.deb build/eriface_0.1.0+test2_amd64.deb
