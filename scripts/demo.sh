#!/usr/bin/env bash
# Set-up command (a): installs the Debian packages, builds (preset "default") and runs the
# main job on the built-in default input: the synthetic camera through the pipeline to the
# headless renderer, writing out/demo.avi (the avatar) and out/demo.fap; the first second
# of the synthetic person is taken as the neutral face (calibration in out/state).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
cmake --preset default
cmake --build --preset default
mkdir -p out
./build/default/firmware-app/eriface-tools run --source synth:seed=1 --display headless \
  --record out/demo.avi --fap-out out/demo.fap --stats-json out/demo-stats.json --frames 240 \
  --calibrate-from-start --state-dir out/state
