#!/usr/bin/env bash
# Trains models/default.erim from synthetic and real people, deterministically:
#   training identities: synth seeds 101-180 and 301-420 (200 people, 480 frames each, 24 fps),
#     each frame also mirrored (the trainer's default); seeds 301-420 also wink (synth
#     --winks: one upper lid closes, the other stays), so that the lids learn apart: trained
#     on people who close both lids together only, a model gave a wink's closed lid 3 % of the
#     lids' difference above the open one (README, "Winks")
#   real people: the GRID speakers and the ORL people (scripts/label-realfaces.sh labels them
#     with the landmark teacher; the folders its index marks "train", whose licences allow a
#     shipped model), each frame also mirrored; their unlabelled FAPs learn from the
#     synthetic people only. Needs the shared data (ERIFACE_SHARED, default ../shared).
#   evaluation identities: synth seeds 201-225 (never used for training; the README's table
#     is on 201-205)
# The lower face's eigen-ERIs keep 98.5 % of its variance (at most 160), so does the mouth
# box the lip corners regress on: their cues are in the smaller components; the upper face's
# keep 96 % (more did not help the brows and lids behind the product's own face tracker); the
# mouth's flow features 95 % (98.5 % gave the corners about the same with twice the features),
# and so do the upper face's (brows and lids). The ERI is light-normalised (train's default,
# --light median-halves): docs/architecture.md has the before / after of both. The mid upper
# lip and the stretch regress with the lip corners on the mouth box and its flow, the jaw on
# every region's features (train's defaults, --lips-from mouth, --jaw-from whole-face).
# The mouth's FAPs' linear terms read the ERI over the mouth beside its flow, the upper
# lids' the ERI over the eyes (train's defaults; docs/architecture.md, "The mouth's ERI").
# The brows' and lids', and the jaw's, cheeks' and head pose's SVRs train on 4500 synthetic
# frames each, the mouth's (corners, stretch, mid upper lip) on 10500, and every real frame
# (about 1,740 with the mirror copies) joins each: about the 6000 / 12000 of the synthetic-only model (on 25 held-out
# identities FAP 12 / 13 r 0.894 / 0.909 with 6000, 0.912 / 0.923 with 12000). More would
# exceed the device's per-frame budget (eriface bench: the lower face's group is the
# costliest) and the model's 8 MB; the shipped model is then reduced (below). Data is cached
# in build/data-v2 (v2: pupils as eye truth, outer lips following the inner ones) and
# build/data-v2-winks (the winking people: 301-420 to train, 201-225 to evaluate the winks);
# the report goes to build/model-report/index.html. On 2 cores: about an hour the first time
# (about 40 minutes of it rendering and labelling the people), about 20 minutes with the data
# cached.
set -euo pipefail
cd "$(dirname "$0")/.."
# The tools as built from this checkout (an incremental build: a stale binary would train
# with old code), or ERIFACE_TOOLS.
bin=${ERIFACE_TOOLS:-./build/default/firmware-app/eriface-tools}
[ -n "${ERIFACE_TOOLS:-}" ] || { cmake --preset default >/dev/null && cmake --build --preset default; }
data=build/data-v2
winks=build/data-v2-winks
mkdir -p "$data" "$winks" models
synth() {
  if [ ! -f "$data/seed$1/meta.json" ]; then "$bin" synth --out "$data/seed$1" --frames 480 --seed "$1" >/dev/null; fi
}
synth_winks() {
  if [ ! -f "$winks/seed$1/meta.json" ]; then
    "$bin" synth --out "$winks/seed$1" --frames 480 --seed "$1" --winks >/dev/null
  fi
}
export -f synth synth_winks; export bin data winks
plain_seeds="$(seq 101 180)"
wink_seeds="$(seq 301 420)"
eval_seeds="$(seq 201 225)"
echo $plain_seeds $eval_seeds | tr ' ' '\n' | xargs -P "$(nproc)" -I{} bash -c 'synth {}'
echo $wink_seeds $eval_seeds | tr ' ' '\n' | xargs -P "$(nproc)" -I{} bash -c 'synth_winks {}'
ERIFACE_TOOLS="$bin" ./scripts/label-realfaces.sh
synth_only=()
for s in $plain_seeds; do synth_only+=(--data "$data/seed$s"); done
for s in $wink_seeds; do synth_only+=(--data "$winks/seed$s"); done
args=("${synth_only[@]}")
while IFS=$'\t' read -r folder person use src; do
  if [ "$use" = train ]; then args+=(--data "build/realfaces/$folder"); fi
done < <(tail -n +2 build/realfaces/index.tsv)
"$bin" train "${args[@]}" --theta 0.96,0.95,0.985,0.985,0.95 --max-j 160 --svr-samples 4500,4500,10500 --out build/default-full.erim --report build/model-report
# The device's budget: each SVR group keeps 2000 / 1300 / 3000 of its 5,900 / 4,900 /
# 11,300 support vectors (the upper face's, the whole face's, the mouth's), chosen greedily
# (rounds of refitting and adding those that best explain what is left) and refitted to the
# full model's outputs on every 4th frame of the synthetic people (and its mirror image) and
# on every real frame, weighing 30 (eriface-tools reduce; 8-10 minutes, about 10 GB of
# memory). The engine's SVR then costs a quarter. Forcing the real people's support vectors
# in instead (the release before) left a fifth to a third of the budget to choose: seeds
# 201-225 0.868 against the full model's 0.890; greedily 0.884 (README, "The default model").
keep=()
while IFS=$'\t' read -r folder person use src; do
  if [ "$use" = train ]; then keep+=(--keep-data "build/realfaces/$folder"); fi
done < <(tail -n +2 build/realfaces/index.tsv)
"$bin" reduce --model build/default-full.erim "${synth_only[@]}" "${keep[@]}" --budget 2000,1300,3000 --every 4 \
  --select greedy --no-keep-svs --ridge 1e-7 --keep-weight 30 --out models/default.erim > build/model-report/reduce.txt
eval_args=()
for s in $eval_seeds; do eval_args+=(--data "$data/seed$s"); done
"$bin" eval --model models/default.erim "${eval_args[@]}"
"$bin" eval --model models/default.erim "${eval_args[@]}" --json > build/model-report/eval.json
# The same held-out people winking (synth --winks): whether the avatar winks with them.
wink_eval=()
for s in $eval_seeds; do wink_eval+=(--data "$winks/seed$s"); done
"$bin" eval --model models/default.erim "${wink_eval[@]}" --json > build/model-report/eval-winks.json
# The real people, all of them (the evaluation-only ones too): how the model does against
# the teacher with the device's alignment. They are in its training data but the evaluation-
# only ones: scripts/realfaces-kfold.sh gives the person-disjoint figures.
real_args=()
while IFS=$'\t' read -r folder person use src; do real_args+=(--data "build/realfaces/$folder"); done \
  < <(tail -n +2 build/realfaces/index.tsv)
"$bin" eval --model models/default.erim "${real_args[@]}" --json > build/model-report/eval-real.json
# What the reduction costs: the full model on the same people.
"$bin" eval --model build/default-full.erim "${eval_args[@]}" --json > build/model-report/eval-full.json
"$bin" eval --model build/default-full.erim "${real_args[@]}" --json > build/model-report/eval-real-full.json
# The real people's composite winks (eriface-tools winks: a clip's blink joined to a frame
# with both eyes open at the face's midline; no real recording here winks): does the model
# tell one closed eye from two? (The people are in its training, their winks are not.)
wink_real=()
while IFS=$'\t' read -r folder person use src; do
  w=build/realfaces-winks/$folder
  [ "$w/meta.json" -nt "build/realfaces/$folder/labels.fap" ] || "$bin" winks --data "build/realfaces/$folder" --out "$w" >/dev/null 2>&1 || continue
  wink_real+=(--data "$w")
done < <(tail -n +2 build/realfaces/index.tsv)
if [ ${#wink_real[@]} -gt 0 ]; then
  "$bin" eval --model models/default.erim "${wink_real[@]}" --json > build/model-report/eval-real-winks.json
fi
