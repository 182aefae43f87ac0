#!/usr/bin/env bash
# Enrollment on held-out imitating synthetic people (issue 21): the device's personal model
# against the generic one, and two bounds on what a linear personal model could gain
# (scripts/enroll-bound.py: a ridge on every engine feature, fitted to the person's true FAPs
# or to the enrollment's frames).
#
#   scripts/enroll-bound.sh                # seeds 201-208, the shipped model
#   ENROLL_SEEDS="201 202" ENROLL_MODEL=F ENROLL_OUT=DIR scripts/enroll-bound.sh
#
# Each person copies the avatar's 30-s sequence with their own gain (0.6-1.2) and delay
# (0.2-0.6 s), then performs 60 s of their own. Needs python3-numpy. About 2 minutes a person
# on 2 cores (most of it rendering; the folders are kept in ENROLL_OUT for the next run).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${ERIFACE_TOOLS:-./build/default/firmware-app/eriface-tools}
[ -n "${ERIFACE_TOOLS:-}" ] || { cmake --preset default >/dev/null && cmake --build --preset default; }
model=${ENROLL_MODEL:-models/default.erim}
out=${ENROLL_OUT:-build/enroll}
seeds=${ENROLL_SEEDS:-201 202 203 204 205 206 207 208}
gains=(0.6 0.75 0.9 1.05 1.2 0.7 1.0 1.15)
delays=(0.2 0.35 0.5 0.6 0.3 0.45 0.25 0.55)
mkdir -p "$out"
k=0
folders=()
bound_args=()
for s in $seeds; do
  d="$out/im-$s"
  g=${gains[$((k % 8))]}
  l=${delays[$((k % 8))]}
  if [ ! -f "$d/meta.json" ]; then "$bin" synth --out "$d" --seed "$s" --frames 1440 --imitate "$g,$l" >/dev/null; fi
  "$bin" eval --model "$model" --data "$d" --features-out "$d/features.csv" --dump "$d/dump.csv" >/dev/null
  folders+=(--data "$d")
  bound_args+=("$d/features.csv" "$d/dump.csv" "$d/meta.json")
  k=$((k + 1))
done
echo "== the device's enrollment, replayed (eval --enroll)"
"$bin" eval --model "$model" "${folders[@]}" --enroll --enroll-dump "$out/enroll.csv"
echo "== the bounds: a ridge on every feature (scripts/enroll-bound.py)"
/usr/bin/python3 scripts/enroll-bound.py "$out/enroll.csv" "${bound_args[@]}"
