#!/usr/bin/env bash
# Set-up command (b): installs the Debian packages, builds and runs every test in the
# "default" and "asan" (AddressSanitizer + UndefinedBehaviorSanitizer) presets, core with
# the lock-free pipeline parts under "tsan" (ThreadSanitizer), every parser of outside input
# fuzzed for 30 s a target ("fuzz": libFuzzer, scripts/fuzz.sh runs them longer), core's tests cross-built
# for arm64 and armhf under qemu-user ("aarch64", "armhf": the digest test among them);
# then the amd64 Debian package is built and tested (tests/deb/test-package.sh), and the
# kiosk VM system test runs (tests/vm/vm-test.sh), once whole and once with the button
# press left out, which must fail at that step.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
./scripts/install-cross-deps.sh arm64 armhf
./scripts/fetch-test-images.sh
./scripts/fetch-test-tools.sh
for preset in default asan tsan fuzz aarch64 armhf; do
  echo "== preset $preset =="
  cmake --preset "$preset"
  cmake --build --preset "$preset"
  ctest --preset "$preset"
done
# The Debian packages (the kiosk's and the tools'): built, lintian-clean, and installed,
# upgraded, removed and purged in a throwaway Debian 12 root (needs root for the chroot; the
# root is cached in build/).
echo "== Debian package =="
ERIFACE_PACKAGE_VERSION=0.1.0+test1 ./scripts/build-deb.sh amd64
ERIFACE_PACKAGE_VERSION=0.1.0+test2 ./scripts/build-deb.sh amd64
tests/deb/test-package.sh build/eriface_0.1.0+test1_amd64.deb build/eriface_0.1.0+test2_amd64.deb \
  build/eriface-tools_0.1.0+test1_amd64.deb

# The kiosk in a virtual machine: the package on real vivid, bochs-drm and gpio-sim drivers.
echo "== kiosk VM =="
tests/vm/vm-test.sh build/vm-test
# The test of the test: without the button press it must fail, and say so at that step.
echo "== kiosk VM without the button press (must fail at 'button') =="
if ERIFACE_VM_BREAK=button tests/vm/vm-test.sh build/vm-test-break > build/vm-test-break.log 2>&1; then
  echo "test.sh: the VM test passed with the button press left out" >&2
  exit 1
fi
if ! grep -q "vm test FAILED: step 'button' failed" build/vm-test-break.log; then
  cat build/vm-test-break.log >&2
  echo "test.sh: the VM test without the button press did not fail at the button step" >&2
  exit 1
fi
grep "vm test FAILED" build/vm-test-break.log
