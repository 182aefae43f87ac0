#!/usr/bin/env bash
# Person-disjoint k-fold evaluation on the labelled real people (scripts/label-realfaces.sh):
# the people are dealt into K folds (sorted by name, in turn); for each fold a model is
# trained on the synthetic people and the real people of the other folds whose licence
# allows training (index.tsv's "train"), and evaluated on the fold's people with the
# device's own alignment. No person is in both the training and the test of a fold. The
# pooled per-frame r and RMSE against the teacher per FAP go to build/kfold/table.md (with the
# fold's people's composite winks, eriface-tools winks, cached in build/realfaces-winks), beside
# the same protocol without real people (synthetic only) as the baseline; with the gain, the
# direction and a row per kind of recording (scripts/kfold-table.py, which reruns on OUT).
#
#   scripts/realfaces-kfold.sh [K]          (default K = 4)
#
# Environment: ERIFACE_SHARED (default ../shared) as label-realfaces.sh takes it;
# KFOLD_SYNTH_SEEDS (default "101-180 301-420", the default model's training people), of
# which those in KFOLD_WINK_SEEDS (default "301-420", as the default model) wink (synth
# --winks, cached in build/data-v2-winks; "" for none);
# KFOLD_TRAIN_ARGS (default: the default model's training options); KFOLD_OUT (default
# build/kfold: a fold whose model is there is not trained again). With the full synthetic
# set, one fold trains in about 15 minutes here: K = 4 with the baseline is about 2 hours.
set -euo pipefail
cd "$(dirname "$0")/.."
K=${1:-4}
bin=${ERIFACE_TOOLS:-./build/default/firmware-app/eriface-tools}
[ -x "$bin" ] || [ -n "${ERIFACE_TOOLS:-}" ] || { cmake --preset default && cmake --build --preset default; }
real=build/realfaces
real_winks=build/realfaces-winks
[ -f "$real/index.tsv" ] || ERIFACE_TOOLS="$bin" scripts/label-realfaces.sh
data=build/data-v2
winks=build/data-v2-winks
out=${KFOLD_OUT:-build/kfold}
mkdir -p "$out" "$data" "$winks"
seeds=()
for range in ${KFOLD_SYNTH_SEEDS:-101-180 301-420}; do
  seeds+=($(seq "${range%-*}" "${range#*-}"))
done
declare -A winking=()
for range in ${KFOLD_WINK_SEEDS-301-420}; do
  for s in $(seq "${range%-*}" "${range#*-}"); do winking[$s]=1; done
done
export bin data winks
synth() {
  if [ "$2" = 1 ]; then
    [ -f "$winks/seed$1/meta.json" ] || "$bin" synth --out "$winks/seed$1" --frames 480 --seed "$1" --winks >/dev/null
  else
    [ -f "$data/seed$1/meta.json" ] || "$bin" synth --out "$data/seed$1" --frames 480 --seed "$1" >/dev/null
  fi
}
export -f synth
for s in "${seeds[@]}"; do echo "$s ${winking[$s]:-0}"; done | xargs -P "$(nproc)" -L 1 bash -c 'synth "$0" "$1"'
read -r -a train_args <<<"${KFOLD_TRAIN_ARGS:---theta 0.96,0.95,0.985,0.985,0.95 --max-j 160 --svr-samples 6000,6000,12000}"
synth_args=()
for s in "${seeds[@]}"; do
  if [ -n "${winking[$s]:-}" ]; then synth_args+=(--data "$winks/seed$s"); else synth_args+=(--data "$data/seed$s"); fi
done

synthetic_model=models/default.erim
if [ -n "${KFOLD_SYNTH_SEEDS:-}${KFOLD_TRAIN_ARGS:-}" ] || [ "${KFOLD_WINK_SEEDS-301-420}" != 301-420 ]; then
  synthetic_model="$out/synthetic.erim"
  [ -f "$synthetic_model" ] || "$bin" train "${synth_args[@]}" "${train_args[@]}" --out "$synthetic_model" \
    2> "$out/synthetic.train.log"
fi

mapfile -t people < <(tail -n +2 "$real/index.tsv" | cut -f2 | sort -u)
fold_of() { # person -> fold
  local i
  for i in "${!people[@]}"; do [ "${people[$i]}" = "$1" ] && { echo $((i % K)); return; }; done
}
for ((f = 0; f < K; f++)); do
  test_args=(); train_real=()
  while IFS=$'\t' read -r folder person use src; do
    if [ "$(fold_of "$person")" = "$f" ]; then test_args+=(--data "$real/$folder")
    elif [ "$use" = "train" ]; then train_real+=(--data "$real/$folder"); fi
  done < <(tail -n +2 "$real/index.tsv")
  model="$out/fold$f-real.erim"
  if [ ! -f "$model" ]; then
    echo "kfold: fold $f/$K: training on ${#seeds[@]} synthetic people and $((${#train_real[@]} / 2)) real folders"
    "$bin" train "${synth_args[@]}" "${train_real[@]}" "${train_args[@]}" --out "$model" 2> "$out/fold$f-real.train.log"
  fi
  "$bin" eval --model "$model" "${test_args[@]}" --json --dump "$out/fold$f-real.csv" > "$out/fold$f-real.json"
  # The fold's people's composite winks (eriface-tools winks: a blink's half beside an open
  # frame's), which no real recording has: does the model tell one closed eye from two?
  wink_args=()
  for a in "${test_args[@]}"; do
    [ "$a" = --data ] && continue
    w="$real_winks/$(basename "$a")"
    # made again when the clip was labelled again since
    [ "$w/meta.json" -nt "$a/labels.fap" ] || "$bin" winks --data "$a" --out "$w" >/dev/null 2>&1 || continue
    wink_args+=(--data "$w")
  done
  if [ ${#wink_args[@]} -gt 0 ]; then
    "$bin" eval --model "$model" "${wink_args[@]}" --json --dump "$out/fold$f-winks.csv" > "$out/fold$f-winks.json"
  fi
  # The baseline: the same synthetic people alone (no real person in training: one model
  # serves every fold; with the default seeds and options it is models/default.erim).
  "$bin" eval --model "$synthetic_model" "${test_args[@]}" --json --dump "$out/fold$f-synthetic.csv" \
    > "$out/fold$f-synthetic.json"
done
# What the figures came from, beside them.
{
  echo "folds: $K (people sorted by name, in turn)"
  echo "synthetic seeds: ${KFOLD_SYNTH_SEEDS:-101-180 301-420} (winking: ${KFOLD_WINK_SEEDS-301-420})"
  echo "train options: ${train_args[*]}"
  echo "labels' head motion: $(python3 -c 'import json, sys; print(json.load(open(sys.argv[1])).get("head_motion", "similarity"))' \
    "$real/$(tail -n +2 "$real/index.tsv" | head -1 | cut -f1)/meta.json")"
  echo "source: $(git rev-parse --short HEAD 2>/dev/null || echo unknown)$(git diff --quiet 2>/dev/null || echo ' (with changes)')"
} > "$out/protocol.txt"
python3 scripts/kfold-table.py "$out" "$K"
echo "kfold: table in $out/table.md (the protocol in $out/protocol.txt)"
