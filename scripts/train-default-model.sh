#!/usr/bin/env bash
# Trains models/default.erim from synthetic people, deterministically:
#   training identities: synth seeds 101-180 and 301-420 (200 people, 480 frames each, 24 fps),
#     each frame also mirrored (the trainer's default)
#   evaluation identities: synth seeds 201-225 (never used for training; the README's table
#     is on 201-205)
# The lower face's eigen-ERIs keep 98.5 % of its variance (at most 160), so does the mouth
# box the lip corners regress on: their cues are in the smaller components; the upper face's
# keep 96 % (more did not help the brows and lids behind the product's own face tracker); the
# mouth's flow features 95 % (98.5 % gave the corners about the same with twice the features).
# The brows', lids', jaw's, mid lips', cheeks' and head pose's SVRs train on 6000 frames each,
# the lip corners' on 12000 (on 25 held-out identities FAP 12 / 13 r 0.894 / 0.909 with
# 6000, 0.912 / 0.923 with 12000); more would exceed the device's per-frame budget (eriface
# bench: the lower face's group is the costliest). Data is cached in build/data-v2 (v2: pupils as
# eye truth, outer lips following the inner ones); the report goes to
# build/model-report/index.html. On 2 cores: 35-50 minutes the first time (20-38 of them
# rendering the people), 13 with the data cached.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=./build/default/firmware-app/eriface-tools
[ -x "$bin" ] || { cmake --preset default && cmake --build --preset default; }
data=build/data-v2
mkdir -p "$data" models
synth() {
  if [ ! -f "$data/seed$1/meta.json" ]; then "$bin" synth --out "$data/seed$1" --frames 480 --seed "$1" >/dev/null; fi
}
export -f synth; export bin data
train_seeds="$(seq 101 180) $(seq 301 420)"
eval_seeds="$(seq 201 225)"
echo $train_seeds $eval_seeds | tr ' ' '\n' | xargs -P "$(nproc)" -I{} bash -c 'synth {}'
args=()
for s in $train_seeds; do args+=(--data "$data/seed$s"); done
"$bin" train "${args[@]}" --theta 0.96,0.985,0.985,0.95 --max-j 160 --svr-samples 6000,6000,12000 --out models/default.erim --report build/model-report
eval_args=()
for s in $eval_seeds; do eval_args+=(--data "$data/seed$s"); done
"$bin" eval --model models/default.erim "${eval_args[@]}"
"$bin" eval --model models/default.erim "${eval_args[@]}" --json > build/model-report/eval.json
