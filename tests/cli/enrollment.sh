#!/usr/bin/env bash
# enrollment.sh TOOLS KIOSK DIR: enrollment through `eriface run` on the synthetic camera.
#  1. A visitor who copies the avatar (synth:seed=212,imitate=0.8/0.4) is enrolled from the
#     start: the journal says done, fitted, in use; the personal model is saved; the run keeps
#     24 fps through vision and no allocation on the frame threads while the fit runs (stats
#     JSON); the vision thread may miss 2 of the 1000 frames and the render 50, as the test
#     host renders on the same two cores (as in the soak), every frame counted.
#  2. The next run loads it; `eriface enroll --forget` (the kiosk program, through the pid
#     file) removes it and the run says the generic model is used.
#  3. A visitor who does not copy (imitate=0/0.4: still, a neutral face) is told so after
#     three expressions, and nothing is saved.
#  4. Another visitor calibrates (SIGUSR1) while the first one's model is being fitted (held
#     back 5 s by [testing] fit_delay_ms): that model is neither used nor saved.
set -euo pipefail
tools=$1; kiosk=$2; dir=$3
rm -rf "$dir"; mkdir -p "$dir"
fail() { echo "enrollment.sh: $*" >&2; exit 1; }

"$tools" run --source synth:seed=212,imitate=0.8/0.4 --display headless --frames 1000 --enroll-from-start \
  --state-dir "$dir/state" --stats-json "$dir/stats.json" > "$dir/run1.log" 2>&1 || { cat "$dir/run1.log"; fail "run 1 failed"; }
cat "$dir/run1.log"
grep -q "enrollment done: 1[0-9] expressions accepted\|enrollment done: 9 expressions accepted" "$dir/run1.log" || fail "no enrollment done"
grep -q "personal model fitted in" "$dir/run1.log" || fail "no fit"
grep -q "personal model in use (swapped between two frames), saved to $dir/state/personal.erip" "$dir/run1.log" || fail "no swap"
[ -s "$dir/state/personal.erip" ] || fail "no personal model saved"
python3 - "$dir/stats.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print("stats:", s["fps"], s["dropped"], "allocations", s["allocations_after_warmup"])
# The capture and vision keep 24 fps while the fit runs; the render (llvmpipe, 29 ms of a
# 41.7 ms frame on this host) may drop 5 % here, as in the soak, every frame counted.
assert s["fps"]["vision"] >= 23.9, "vision below 23.9 fps"
assert s["dropped"]["vision"] <= 2, "vision dropped more than 2 of 1000 frames"
assert s["dropped"]["render"] <= 50, "the render dropped more than 50 of 1000 frames"
assert s["frames_displayed"] + s["dropped"]["render"] + s["dropped"]["vision"] == s["frames_captured"], "frames unaccounted for"
assert s["allocations_after_warmup"] == 0, "the frame threads allocated"
PY

# 2. Loaded at the next start; forgotten on request.
"$tools" run --source synth:seed=212 --display none --frames 240 --state-dir "$dir/state" --pid-file "$dir/pid" \
  > "$dir/run2.log" 2>&1 &
run=$!
# The synthetic camera renders its frames before the run starts (a minute on a loaded host).
for _ in $(seq 1 1200); do [ -s "$dir/pid" ] && break; sleep 0.1; done
sleep 1
"$kiosk" enroll --forget --pid-file "$dir/pid" || fail "eriface enroll --forget failed"
wait "$run" || { cat "$dir/run2.log"; fail "run 2 failed"; }
cat "$dir/run2.log"
grep -q "personal model loaded from $dir/state/personal.erip" "$dir/run2.log" || fail "not loaded at start"
grep -q "personal model $dir/state/personal.erip removed (eriface enroll --forget)" "$dir/run2.log" || fail "not forgotten"
[ ! -e "$dir/state/personal.erip" ] || fail "the personal model is still there"

# 3. A visitor who does not copy: told, and nothing is saved.
"$tools" run --source synth:seed=213,imitate=0/0.4 --display none --frames 400 --enroll-from-start \
  --state-dir "$dir/state3" > "$dir/run3.log" 2>&1 || { cat "$dir/run3.log"; fail "run 3 failed"; }
cat "$dir/run3.log"
grep -q "enrollment ended: not following" "$dir/run3.log" || fail "a visitor who did not copy was not told"
[ ! -e "$dir/state3/personal.erip" ] || fail "a personal model was saved for a visitor who did not copy"
# 4. A calibration while the fit runs: the fitted model belongs to someone who has gone.
printf '[testing]\nfit_delay_ms = 5000\n' > "$dir/late.toml"
"$tools" run --config "$dir/late.toml" --source synth:seed=212,imitate=0.8/0.4 --display none --frames 980 \
  --enroll-from-start --state-dir "$dir/state4" --pid-file "$dir/pid4" > "$dir/run4.log" 2>&1 &
run=$!
for _ in $(seq 1 1200); do grep -q "^eriface: source " "$dir/run4.log" && break; sleep 0.1; done
for _ in $(seq 1 900); do grep -q "enrollment done" "$dir/run4.log" && break; sleep 0.1; done
grep -q "enrollment done" "$dir/run4.log" || { kill "$run"; cat "$dir/run4.log"; fail "run 4: no enrollment done"; }
kill -USR1 "$(cat "$dir/pid4")"
wait "$run" || { cat "$dir/run4.log"; fail "run 4 failed"; }
cat "$dir/run4.log"
grep -q "personal model not used: a calibration or a request came while it was being fitted" "$dir/run4.log" ||
  fail "a model fitted for the previous visitor was not dropped"
! grep -q "personal model in use" "$dir/run4.log" || fail "a model fitted for the previous visitor was swapped in"
[ ! -e "$dir/state4/personal.erip" ] || fail "a model fitted for the previous visitor was saved"
echo "enrollment.sh: passed"
