#!/usr/bin/env bash
# Builds the Debian packages: build/eriface_<version>_<arch>.deb (the kiosk) and
# build/eriface-tools_<version>_<arch>.deb (training, evaluation, benchmarks, detection, the
# synthetic camera), then checks each with lintian (errors fail the build). amd64 is built here; arm64 is cross-built in a
# throwaway Debian 12 root (mmdebstrap, cached in build/deb-build-cache/) that has the
# cross compiler and the -dev:arm64 packages: Debian 12's libopencv-dev:arm64 cannot be
# installed next to libopencv-dev:amd64, so they never touch this machine. arm64 needs root.
#
#   scripts/build-deb.sh                # amd64 and arm64
#   scripts/build-deb.sh amd64          # one architecture
#   ERIFACE_PACKAGE_VERSION=0.1.1 scripts/build-deb.sh amd64   # another version (upgrade tests)
set -euo pipefail
cd "$(dirname "$0")/.."
arches=("$@")
[ ${#arches[@]} -gt 0 ] || arches=(amd64 arm64)
version=${ERIFACE_PACKAGE_VERSION:-}
./scripts/install-deps.sh
./scripts/install-missing.sh build-deb lintian >/dev/null
for arch in "${arches[@]}"; do
  case "$arch" in
    amd64)
      preset=package-amd64
      cmake --preset "$preset" "-DERIFACE_PACKAGE_VERSION=$version" >/dev/null
      cmake --build --preset "$preset"
      (cd "build/$preset" && cpack -G DEB >/dev/null)
      ;;
    arm64)
      preset=package-arm64
      # Configured in the build root (source at /src): a tree configured elsewhere is dropped.
      if [ -f build/$preset/CMakeCache.txt ] && ! grep -q '^CMAKE_HOME_DIRECTORY:INTERNAL=/src$' build/$preset/CMakeCache.txt; then
        rm -rf "build/$preset"
      fi
      ./scripts/cross-root.sh arm64 sh -c "cmake --preset $preset -DERIFACE_PACKAGE_VERSION=$version >/dev/null &&
        cmake --build --preset $preset && cd build/$preset && cpack -G DEB >/dev/null"
      ;;
    *) echo "build-deb: unknown architecture '$arch' (amd64, arm64)" >&2; exit 2 ;;
  esac
  for name in eriface eriface-tools; do
    deb=$(ls -t build/$preset/${name}_*_"$arch".deb | head -1)
    cp "$deb" build/
    echo "build-deb: $(basename "$deb"): $(du -h "$deb" | cut -f1)"
    # Errors fail; warnings are shown.
    lintian --fail-on error --suppress-tags no-manual-page "build/$(basename "$deb")"
  done
done
