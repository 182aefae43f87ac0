#!/usr/bin/env bash
# Installs what the cross builds need: Debian's cross compilers, qemu-user (the cross-built
# tests run under it) and the target's multiarch packages.
#
#   scripts/install-cross-deps.sh [arm64] [armhf]          # for ctest --preset aarch64 / armhf
#   scripts/install-cross-deps.sh --full arm64             # also every -dev:arm64 the program needs
#                                                          # (the arm64 Debian package)
# Default: arm64 and armhf, tests only. Works as root or through sudo. Safe to run again.
set -euo pipefail
if [ "$(id -u)" -eq 0 ]; then SUDO=""; else SUDO="sudo"; fi

full=0
arches=()
for a in "$@"; do
  case "$a" in
    --full) full=1 ;;
    arm64|armhf) arches+=("$a") ;;
    *) echo "install-cross-deps: unknown argument '$a' (arm64, armhf, --full)" >&2; exit 2 ;;
  esac
done
[ ${#arches[@]} -gt 0 ] || arches=(arm64 armhf)

# The program's libraries (scripts/install-deps.sh has the host's list; these are the ones
# with architecture-specific files).
FULL_DEV=(libopencv-dev libegl-dev libgles-dev libgbm-dev libdrm-dev libcamera-dev libgpiod-dev
          libsystemd-dev libturbojpeg0-dev libsvm-dev libtomlplusplus-dev)

pkgs=(qemu-user pkg-config)
for a in "${arches[@]}"; do
  pkgs+=("crossbuild-essential-$a" "libgtest-dev:$a")
  if [ $full -eq 1 ]; then
    for p in "${FULL_DEV[@]}"; do pkgs+=("$p:$a"); done
  fi
done

for a in "${arches[@]}"; do
  if ! dpkg --print-foreign-architectures | grep -qx "$a"; then
    echo "install-cross-deps: adding the $a architecture to dpkg"
    $SUDO dpkg --add-architecture "$a"
  fi
done

missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-cross-deps: all ${#pkgs[@]} packages already installed"
  exit 0
fi
echo "install-cross-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
