#!/usr/bin/env bash
# state_readonly.sh TOOLS DIR: the state directory stops being writable while the service
# runs (immutable for root, whom permissions do not stop; read-only for anyone else), and a
# calibration is taken then: the journal says it was accepted but not saved and why, the
# calibration file on disk is the old one, byte for byte, and the run goes on to its end
# and exits 0.
set -euo pipefail
tools=$1; dir=$2
fail() { echo "state_readonly.sh: $*" >&2; exit 1; }
unlock() { if [ "$(id -u)" = 0 ]; then chattr -i "$dir/state" 2>/dev/null || true; else chmod u+w "$dir/state" 2>/dev/null || true; fi; }
[ -d "$dir/state" ] && unlock
rm -rf "$dir"; mkdir -p "$dir/state"
"$tools" run --source synth:seed=3 --display none --frames 480 --calibrate-from-start --state-dir "$dir/state" \
  --pid-file "$dir/pid" --stats-json "$dir/stats.json" > "$dir/run.log" 2>&1 &
run=$!
trap 'unlock; kill "$run" 2>/dev/null || true' EXIT
for _ in $(seq 1 300); do grep -q "calibration accepted .*saved to" "$dir/run.log" && break; sleep 0.1; done
grep -q "calibration accepted .*saved to" "$dir/run.log" || { cat "$dir/run.log"; fail "the first calibration was not saved"; }
before=$(sha256sum "$dir/state/calibration.eric")
if [ "$(id -u)" = 0 ]; then chattr +i "$dir/state"; else chmod a-w "$dir/state"; fi
kill -USR1 "$(cat "$dir/pid")"
for _ in $(seq 1 300); do grep -q "calibration accepted but not saved" "$dir/run.log" && break; sleep 0.1; done
unlock
wait "$run" || { cat "$dir/run.log"; fail "the run did not exit 0"; }
cat "$dir/run.log"
grep -q "calibration accepted but not saved: .*calibration.eric: cannot create a temporary file in $dir/state" "$dir/run.log" ||
  fail "the journal does not say the calibration was not saved, and why"
[ "$(sha256sum "$dir/state/calibration.eric")" = "$before" ] || fail "the calibration on disk changed"
python3 - "$dir/stats.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
assert s["frames_captured"] == 480, "the run did not go on to its end"
assert s["calibration"] == "calibrated", "not calibrated at the end"
PY
echo "state_readonly.sh: passed"
