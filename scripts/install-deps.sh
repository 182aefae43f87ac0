#!/usr/bin/env bash
# Installs the Debian 12 packages eriface needs to build, run and test.
# Works as root or through sudo. Safe to run again.
set -euo pipefail

PKGS=(
  build-essential cmake ninja-build pkg-config git
  # a compiler cache (CMakeLists.txt: the test command builds seven configurations)
  ccache
  # images, video files, cascades, reference detector
  libopencv-dev opencv-data
  # headless and KMS rendering (Mesa)
  libegl-dev libgles-dev libgbm-dev libdrm-dev libegl-mesa0 libgl1-mesa-dri
  # devices and service
  libcamera-dev libgpiod-dev libsystemd-dev libturbojpeg0-dev
  # avatars from glTF files (tinygltf; meshopt-compressed buffers; WebP textures)
  libtinygltf-dev libmeshoptimizer-dev libwebp-dev
  # training
  libeigen3-dev libsvm-dev
  # config, JSON, command line
  libtomlplusplus-dev nlohmann-json3-dev libcli11-dev
  # tests and benchmarks; the house rules (formatting, python3 for the function-length check)
  libgtest-dev libgmock-dev libbenchmark-dev clang-format python3
  # systemd-analyze (the unit file check)
  systemd
  # libFuzzer (the fuzz preset: clang's compiler-rt)
  clang libclang-rt-14-dev
  # libfaketime (the wall clock moved under a running service: cli.wall_clock_jump)
  faketime
)

# Counted only when installed for this machine's architecture (a foreign libopencv-dev:arm64
# from a cross build is not the native one).
exec "$(dirname "$0")/install-missing.sh" install-deps "${PKGS[@]}"
