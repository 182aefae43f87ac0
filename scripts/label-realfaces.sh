#!/usr/bin/env bash
# Labels the real people of the shared data with the landmark teacher (eriface-tools label):
# one dataset folder per clip or per person's stills, in build/realfaces/PERSON__NAME/
# (video.avi, labels.fap, meta.json, and overlays/ to look at), listed with each folder's
# person and use in build/realfaces/index.tsv.
#
#   scripts/label-realfaces.sh
#
# Needs the shared data: ERIFACE_SHARED (default ../shared) holds realfaces/ and
# models/teacher-mesh/. Nothing of it is copied into the project; the labels are derived
# data in build/. About 3 minutes on this 2-core machine.
#
# Each row below: the source, the person, the neutral frames (0-based; for stills the
# neutral still's index in natural order), and the use its licence allows:
#   train  - may train the shipped model (GRID: CC BY 4.0; ORL: free with credit to the
#            Olivetti Research Laboratory)
#   eval   - evaluation only (web clips of unknown rights, a clip without its own licence)
# Sources left out: the MEAD clips (research-only terms, and no neutral frame: every clip is
# emotional speech from its first frame); clips with no neutral stretch (the web clips but
# vscodehappy_clip1); a neutral is needed to measure FAPs against. The neutral frames and
# stills were chosen by looking at the frames (grid: the closed mouth before the sentence).
set -euo pipefail
cd "$(dirname "$0")/.."
shared=${ERIFACE_SHARED:-../shared}
faces="$shared/realfaces"
teacher="$shared/models/teacher-mesh/face_landmarks_detector_fp32_cv46.onnx"
for f in "$faces/MANIFEST.tsv" "$teacher"; do
  [ -f "$f" ] || { echo "label-realfaces: $f: missing (set ERIFACE_SHARED to the shared data folder)" >&2; exit 2; }
done
bin=${ERIFACE_TOOLS:-./build/default/firmware-app/eriface-tools}
[ -x "$bin" ] || [ -n "${ERIFACE_TOOLS:-}" ] || { cmake --preset default && cmake --build --preset default; }
out=build/realfaces
mkdir -p "$out"

# source (under realfaces/) | person | neutral | use
table=$(cat <<'ROWS'
grid_lipnet/bbaf2n.mpg|grid_A|0-7|train
grid_lipnet/lbax4n.mpg|grid_C|0-7|train
grid_lipnet/lrwp9a.mpg|grid_E|0-7|train
grid_lipnet/lwbsza.mpg|grid_F|0-7|train
grid_lipnet/pwij3p.mpg|grid_G|0-7|train
grid_lipnet/id2_vcd_swwp2s.mpg|grid_G|0-7|train
grid_lipnet/sbwe5n.mpg|grid_I|0-7|train
grid_lipnet/swiz3n.mpg|grid_J|0-7|train
driving_clips/xportrait_driving_video.mp4|xportrait_man|12-14|eval
web_expression_clips/vscodehappy_clip1.mp4|web_smile_woman|0-8|eval
orl_faces/s01|orl_s01|0|train
orl_faces/s03|orl_s03|9|train
orl_faces/s05|orl_s05|7|train
orl_faces/s06|orl_s06|0|train
orl_faces/s07|orl_s07|7|train
orl_faces/s08|orl_s08|7|train
orl_faces/s09|orl_s09|7|train
orl_faces/s10|orl_s10|9|train
orl_faces/s11|orl_s11|5|train
orl_faces/s12|orl_s12|0|train
orl_faces/s13|orl_s13|0|train
orl_faces/s14|orl_s14|2|train
orl_faces/s15|orl_s15|9|train
orl_faces/s16|orl_s16|1|train
orl_faces/s18|orl_s18|0|train
orl_faces/s19|orl_s19|0|train
orl_faces/s23|orl_s23|5|train
orl_faces/s24|orl_s24|0|train
orl_faces/s25|orl_s25|9|train
orl_faces/s26|orl_s26|0|train
orl_faces/s28|orl_s28|7|train
orl_faces/s29|orl_s29|0|train
orl_faces/s31|orl_s31|0|train
orl_faces/s34|orl_s34|8|train
orl_faces/s36|orl_s36|2|train
orl_faces/s37|orl_s37|2|train
orl_faces/s39|orl_s39|1|train
ROWS
)
export bin teacher faces out
one() {
  IFS='|' read -r src person neutral use <<<"$1"
  name=$(basename "$src"); name=${name%.*}
  dir="$out/${person}__${name}"
  "$bin" label --input "$faces/$src" --teacher "$teacher" --neutral "$neutral" --out "$dir" \
    --overlay "$dir/overlays" --overlay-every 5 2>/dev/null
}
export -f one
printf '%s\n' "$table" | xargs -P "$(nproc)" -I{} bash -c 'one "$@"' _ {}
{
  printf 'folder\tperson\tuse\tsource\n'
  while IFS='|' read -r src person neutral use; do
    name=$(basename "$src"); name=${name%.*}
    printf '%s\t%s\t%s\t%s\n' "${person}__${name}" "$person" "$use" "$src"
  done <<<"$table"
} > "$out/index.tsv"
echo "label-realfaces: $(($(wc -l < "$out/index.tsv") - 1)) folders in $out (index.tsv)"
