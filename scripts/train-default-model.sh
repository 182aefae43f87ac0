#!/usr/bin/env bash
# Trains models/default.erim from synthetic people, deterministically:
#   training identities: synth seeds 101-180 (480 frames each, 24 fps)
#   evaluation identities: synth seeds 201-205 (never used for training)
# Data is cached in build/data-v2 (v2: pupils as eye truth, outer lips following the inner
# ones); the report goes to build/model-report/index.html. Takes about 30 minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=./build/default/firmware-app/eriface
[ -x "$bin" ] || { cmake --preset default && cmake --build --preset default; }
data=build/data-v2
mkdir -p "$data" models
synth() {
  if [ ! -f "$data/seed$1/meta.json" ]; then "$bin" synth --out "$data/seed$1" --frames 480 --seed "$1" >/dev/null; fi
}
export -f synth; export bin data
seq 101 180 | xargs -P "$(nproc)" -I{} bash -c 'synth {}'
seq 201 205 | xargs -P "$(nproc)" -I{} bash -c 'synth {}'
args=()
for s in $(seq 101 180); do args+=(--data "$data/seed$s"); done
"$bin" train "${args[@]}" --svr-samples 4000 --out models/default.erim --report build/model-report
eval_args=()
for s in $(seq 201 205); do eval_args+=(--data "$data/seed$s"); done
"$bin" eval --model models/default.erim "${eval_args[@]}"
"$bin" eval --model models/default.erim "${eval_args[@]}" --json > build/model-report/eval.json
