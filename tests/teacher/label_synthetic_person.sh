#!/usr/bin/env bash
# The landmark teacher end to end on a synthetic person whose FAPs are known: label's FAPs
# follow the truth (brows r >= 0.9, lip corners and jaw r >= 0.6, every labelled FAP's gain
# within 0.6-1.6), its eye centres are the irises and the device finds them there, the
# dataset it writes loads in eval, and the overlays are pictures.
#   label_synthetic_person.sh TOOLS TEACHER.onnx SCRATCH MODEL.erim
set -euo pipefail
tools=$1 teacher=$2 tmp=$3 model=$4
rm -rf "$tmp" && mkdir -p "$tmp"
"$tools" synth --out "$tmp/synth" --frames 144 --seed 207 >/dev/null
"$tools" label --input "$tmp/synth/video.avi" --teacher "$teacher" --neutral 0-23 --out "$tmp/label" \
  --overlay "$tmp/overlays" --overlay-every 48 >/dev/null
"$tools" compare --truth "$tmp/synth" --labels "$tmp/label" --json > "$tmp/compare.json"
python3 - "$tmp/compare.json" <<'PY'
import json, sys
c = json.load(open(sys.argv[1]))
assert c["frames"] == 144, c["frames"]
bad = []
for fap, v in c["faps"].items():
    floor = 0.9 if int(fap) in (31, 32, 33, 34) else 0.6 if int(fap) in (3, 12, 13) else None
    if floor is not None and not v["r"] >= floor: bad.append(f"FAP {fap} r {v['r']:.3f} < {floor}")
    if v["sd_truth"] > 20 and not 0.6 <= v["gain"] <= 1.6: bad.append(f"FAP {fap} gain {v['gain']:.2f}")
assert not bad, "; ".join(bad)
print("teacher on synth seed 207:", {k: round(v["r"], 3) for k, v in c["faps"].items()})
PY
# The eye centres are the irises (mesh points 473 and 468), the convention of synth's pupils
# and of the device's aligner, and the head's motion was removed in 3-D (label's default).
python3 - "$tmp/label/meta.json" <<'PY'
import json, math, sys
m = json.load(open(sys.argv[1]))
assert m["head_motion"] == "3d", m.get("head_motion")
frames = [f for f in m["frames"] if f["label"] == "teacher"]
assert len(frames) >= 100, len(frames)
for f in frames:
    assert math.dist(f["eye_left"], f["landmarks"][473]) < 0.02, f["index"]
    assert math.dist(f["eye_right"], f["landmarks"][468]) < 0.02, f["index"]
    assert 0 <= f["head_turn_deg"] < 30, f["index"]
PY
# The device's alignment finds them where the teacher does: within 3 % of the inter-ocular
# distance on average (1.7 % on this seed, 207).
"$tools" eval --model "$model" --data "$tmp/label" --json > "$tmp/eval.json"
python3 -c 'import json, sys; e = json.load(open(sys.argv[1]))["eye_error_pct"]["mean"]; print(f"eyes: {e:.2f} %"); assert e < 3.0' \
  "$tmp/eval.json"
n=$(ls "$tmp/overlays"/*.png | wc -l)
[ "$n" -eq 3 ] || { echo "expected 3 overlays, found $n"; exit 1; }
grep -q '"labelled_faps"' "$tmp/label/meta.json"
