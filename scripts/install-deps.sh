#!/usr/bin/env bash
# Installs the Debian 12 packages eriface needs to build, run and test.
# Works as root or through sudo. Safe to run again.
set -euo pipefail

if [ "$(id -u)" -eq 0 ]; then SUDO=""; else SUDO="sudo"; fi

PKGS=(
  build-essential cmake ninja-build pkg-config git
  # images, video files, cascades, reference detector
  libopencv-dev opencv-data
  # headless and KMS rendering (Mesa)
  libegl-dev libgles-dev libgbm-dev libdrm-dev libegl-mesa0 libgl1-mesa-dri
  # devices and service
  libcamera-dev libgpiod-dev libsystemd-dev libturbojpeg0-dev
  # training
  libeigen3-dev libsvm-dev
  # config, JSON, command line
  libtomlplusplus-dev nlohmann-json3-dev libcli11-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev
)

# Installed for this machine's architecture (or arch: all): a foreign-architecture copy
# (e.g. libopencv-dev:arm64 from a cross build) does not count.
native=$(dpkg --print-architecture)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status} ${Architecture}\n' "$p" 2>/dev/null |
    grep -Eq "^install ok installed ($native|all)$" || missing+=("$p:$native")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PKGS[@]} packages already installed"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
