#!/usr/bin/env bash
# Set-up command (b): installs the Debian packages, builds and runs every test in the
# "default" and "asan" (AddressSanitizer + UndefinedBehaviorSanitizer) presets, core with
# the lock-free pipeline parts under "tsan" (ThreadSanitizer), every parser of outside input
# fuzzed for 20 s a target ("fuzz": libFuzzer, scripts/fuzz.sh runs them longer), core's tests cross-built
# for arm64 and armhf under qemu-user ("aarch64", "armhf": the digest test among them);
# then the amd64 Debian package is built and tested (tests/deb/test-package.sh), and the
# kiosk VM system test runs (tests/vm/vm-test.sh; a run the guest kernel's own fault broke is
# booted once more). The test of that test (the button press left out must fail at that step;
# a crashed guest kernel is booted again, then fails) is tests/vm/vm-test-break.sh, run after
# changing tests/vm/.
set -euo pipefail
cd "$(dirname "$0")/.."
# Each part's time, printed as it ends and summed up at the end (the 60-minute budget).
t_start=$SECONDS t_part=$SECONDS part="set-up" times=""
section() {
  times+="$(printf '%5d s  %s' $((SECONDS - t_part)) "$part")"$'\n'
  t_part=$SECONDS part=$1
  echo "== $1 == ($((SECONDS - t_start)) s so far)"
}
./scripts/install-deps.sh
./scripts/install-cross-deps.sh arm64 armhf
./scripts/fetch-test-images.sh
./scripts/fetch-test-tools.sh
for preset in default asan tsan fuzz aarch64 armhf; do
  section "preset $preset"
  cmake --preset "$preset"
  cmake --build --preset "$preset"
  ctest --preset "$preset"
done
# The Debian packages (the kiosk's and the tools'): built, lintian-clean, and installed,
# upgraded, removed and purged in a throwaway Debian 12 root (needs root for the chroot; the
# root is cached in build/).
section "Debian package"
ERIFACE_PACKAGE_VERSION=0.1.0+test1 ./scripts/build-deb.sh amd64
ERIFACE_PACKAGE_VERSION=0.1.0+test2 ./scripts/build-deb.sh amd64
tests/deb/test-package.sh build/eriface_0.1.0+test1_amd64.deb build/eriface_0.1.0+test2_amd64.deb \
  build/eriface-tools_0.1.0+test1_amd64.deb

# The kiosk in a virtual machine: the package on real vivid, bochs-drm and gpio-sim drivers.
section "kiosk VM"
tests/vm/vm-test.sh build/vm-test
section "end"
printf 'test.sh: passed in %d s:\n%s' $((SECONDS - t_start)) "$times"
