#!/usr/bin/env bash
# eval_enroll.sh TOOLS DIR: `eriface-tools eval --enroll` on an imitating synthetic person
# (synth --imitate): the enrollment is replayed and the free performance after it scored with
# the generic and the personal model; --enroll-dump writes the frames the enrollment took
# (inside the enrollment block, labelled with the avatar's FAPs) and the scored frames after
# it. A folder without an enrollment block is refused by name.
set -euo pipefail
tools=$1; dir=$2
rm -rf "$dir"; mkdir -p "$dir"
fail() { echo "eval_enroll.sh: $*" >&2; exit 1; }
"$tools" synth --out "$dir/im" --seed 211 --frames 120 --imitate 0.9,0.3 >/dev/null
"$tools" eval --model "$(dirname "$0")/../../models/default.erim" --data "$dir/im" --enroll --json \
  --enroll-dump "$dir/enroll.csv" > "$dir/eval.json" || fail "eval --enroll failed"
python3 - "$dir" <<'PY'
import csv, json, sys
d = sys.argv[1]
meta = json.load(open(d + "/im/meta.json"))["enrollment"]
res = json.load(open(d + "/eval.json"))
seq = res["sequences"][0]
assert seq["end"] == "done", seq["end"]
assert len(seq["expressions_taken"]) >= 8, seq["expressions_taken"]
assert 0.5 < res["generic_mean_r"] <= 1 and 0.5 < res["personal_mean_r"] <= 1, res
rows = list(csv.reader(open(d + "/enroll.csv")))
hdr = rows[0]
assert hdr[:4] == ["folder", "kind", "frame", "step"], hdr
nz = sum(h.startswith("z") for h in hdr)
assert nz == 10 + 21, nz  # the ten features and the generic estimates but head pose
enroll = [r for r in rows[1:] if r[1] == "enroll"]
free = [r for r in rows[1:] if r[1] == "free"]
assert len(enroll) == seq["frames_taken"], (len(enroll), seq["frames_taken"])
lo, hi = meta["start_frame"], meta["start_frame"] + meta["frames"]
assert all(lo <= int(r[2]) < hi for r in enroll), "an enrollment frame outside the block"
frames = [int(r[2]) for r in enroll]
assert frames == sorted(set(frames)), "enrollment frames repeated or out of order"
assert len(free) > 100 and all(int(r[2]) >= hi for r in free), len(free)
smile = [r for r in enroll if r[3] == "1"]
k12 = hdr.index("fap12")
assert smile and all(float(r[k12]) > 100 for r in smile), "the smile's frames not labelled with its corners"
print("eval --enroll:", len(enroll), "enrollment frames,", len(free), "scored; mean r generic",
      round(res["generic_mean_r"], 3), "personal", round(res["personal_mean_r"], 3))
PY
mkdir -p "$dir/plain"
cp "$dir/im/video.avi" "$dir/im/labels.fap" "$dir/plain/"
python3 -c "import json,sys; m=json.load(open(sys.argv[1])); m.pop('enrollment'); json.dump(m, open(sys.argv[2],'w'))" \
  "$dir/im/meta.json" "$dir/plain/meta.json"
if msg=$("$tools" eval --model "$(dirname "$0")/../../models/default.erim" --data "$dir/plain" --enroll 2>&1); then
  fail "a folder without an enrollment block was accepted"
fi
echo "$msg" | grep -q "plain/meta.json: no \"enrollment\" block" || fail "unexpected message: $msg"
echo "eval_enroll.sh: passed"
