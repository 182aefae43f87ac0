#!/usr/bin/env bash
# Installs what the cross builds need: Debian's cross compilers, qemu-user (the cross-built
# tests run under it) and the target's multiarch packages.
#
#   scripts/install-cross-deps.sh [arm64] [armhf]          # for ctest --preset aarch64 / armhf
#
# Default: arm64 and armhf. Works as root or through sudo. Safe to run again.
# The whole program's -dev:arm64 packages are not installed here: Debian 12's
# libopencv-dev:arm64 cannot live next to libopencv-dev:amd64 (installing one removes the
# other), so scripts/build-deb.sh cross-builds the arm64 package in a throwaway root.
set -euo pipefail
if [ "$(id -u)" -eq 0 ]; then SUDO=""; else SUDO="sudo"; fi

arches=()
for a in "$@"; do
  case "$a" in
    arm64|armhf) arches+=("$a") ;;
    *) echo "install-cross-deps: unknown argument '$a' (arm64, armhf)" >&2; exit 2 ;;
  esac
done
[ ${#arches[@]} -gt 0 ] || arches=(arm64 armhf)

pkgs=(qemu-user pkg-config)
for a in "${arches[@]}"; do
  pkgs+=("crossbuild-essential-$a" "libgtest-dev:$a")
done

for a in "${arches[@]}"; do
  if ! dpkg --print-foreign-architectures | grep -x "$a" >/dev/null; then
    echo "install-cross-deps: adding the $a architecture to dpkg"
    $SUDO dpkg --add-architecture "$a"
  fi
done

exec "$(dirname "$0")/install-missing.sh" install-cross-deps "${pkgs[@]}"
