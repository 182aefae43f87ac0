#!/usr/bin/env bash
# Runs a command in a throwaway Debian 12 (amd64) root that has Debian's cross compiler for
# ARCH and every -dev:ARCH package the program needs, with this source tree at /src.
#
#   scripts/cross-root.sh arm64 cmake --build --preset package-arm64
#
# The root is made once with mmdebstrap and cached as build/deb-build-cache/ARCH-root.tar.
# Needs root (mount, chroot).
set -euo pipefail
arch=$1; shift
cd "$(dirname "$0")/.."
src=$(pwd)
[ "$(id -u)" -eq 0 ] || { echo "cross-root: needs root (mount, chroot)"; exit 2; }
./scripts/install-missing.sh cross-root mmdebstrap >/dev/null
# The program's libraries for ARCH, and the host's tools; arch-independent headers too.
dev=(libopencv-dev libegl-dev libgles-dev libgbm-dev libdrm-dev libcamera-dev libgpiod-dev libsystemd-dev
     libturbojpeg0-dev libsvm-dev libtomlplusplus-dev libgtest-dev libtinygltf-dev libmeshoptimizer-dev libwebp-dev)
inc="cmake,ninja-build,pkg-config,crossbuild-essential-$arch,libeigen3-dev,nlohmann-json3-dev,libcli11-dev,dpkg-dev,file"
for p in "${dev[@]}"; do inc+=",$p:$arch"; done
cache=build/deb-build-cache
mkdir -p "$cache"
tarball="$cache/$arch-root-$(echo "$inc" | sha256sum | cut -c1-12).tar"
if [ ! -f "$tarball" ]; then
  echo "cross-root: making the $arch build root (once; a few minutes)"
  mmdebstrap --quiet --variant=apt --architectures="amd64,$arch" --include="$inc" bookworm "$tarball" \
    http://deb.debian.org/debian
fi
root=$(mktemp -d /tmp/eriface-crossroot.XXXXXX)
cleanup() {
  umount "$root/src" 2>/dev/null || true
  umount "$root/proc" 2>/dev/null || true
  rm -rf "$root"
}
trap cleanup EXIT
tar -C "$root" -xf "$tarball"
mkdir -p "$root/src"
mount --bind "$src" "$root/src"
mount -t proc proc "$root/proc"
chroot "$root" env -C /src "$@"
