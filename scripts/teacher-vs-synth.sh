#!/usr/bin/env bash
# How good are the landmark teacher's labels? It labels synthetic people, whose true FAPs
# are known, and `eriface-tools compare` gives per FAP r, RMSE and gain (the slope of the
# teacher's labels on the truth; 1 when it reads the amounts the avatar was driven with).
#
#   scripts/teacher-vs-synth.sh [--raw] [SEED...]     (default seeds 201-225)
#
# --raw labels without the per-FAP scale (core/teacher/mesh_faps.cpp, meshLabelGain): the
# gains it prints are that scale's measurement (it was set on seeds 101-112).
# Needs the teacher from the shared data: ERIFACE_SHARED (default ../shared) holds
# models/teacher-mesh/face_landmarks_detector_fp32_cv46.onnx. Synthetic people are cached in
# build/data-v2 (as train-default-model.sh does), the labels in build/teacher-synth[-raw].
# About 15 s a person on this 2-core machine.
set -euo pipefail
cd "$(dirname "$0")/.."
shared=${ERIFACE_SHARED:-../shared}
teacher="$shared/models/teacher-mesh/face_landmarks_detector_fp32_cv46.onnx"
[ -f "$teacher" ] || { echo "teacher-vs-synth: $teacher: missing (set ERIFACE_SHARED to the shared data folder)" >&2; exit 2; }
raw=""
out=build/teacher-synth
if [ "${1:-}" = "--raw" ]; then raw=--raw; out=build/teacher-synth-raw; shift; fi
seeds=("$@")
[ ${#seeds[@]} -gt 0 ] || mapfile -t seeds < <(seq 201 225)
bin=${ERIFACE_TOOLS:-./build/default/firmware-app/eriface-tools}
[ -x "$bin" ] || [ -n "${ERIFACE_TOOLS:-}" ] || { cmake --preset default && cmake --build --preset default; }
data=build/data-v2
mkdir -p "$data" "$out"
export bin data out teacher raw
one() {
  [ -f "$data/seed$1/meta.json" ] || "$bin" synth --out "$data/seed$1" --frames 480 --seed "$1" >/dev/null
  "$bin" label --input "$data/seed$1/video.avi" --teacher "$teacher" --neutral 0-23 $raw --out "$out/seed$1" 2>/dev/null
}
export -f one
printf '%s\n' "${seeds[@]}" | xargs -P "$(nproc)" -I{} bash -c 'one {}' >/dev/null
args=()
for s in "${seeds[@]}"; do args+=(--truth "$data/seed$s" --labels "$out/seed$s"); done
"$bin" compare "${args[@]}"
"$bin" compare "${args[@]}" --json > "$out/compare.json"
echo "teacher-vs-synth: ${#seeds[@]} people; JSON in $out/compare.json"
