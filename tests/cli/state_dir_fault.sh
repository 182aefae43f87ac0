#!/usr/bin/env bash
# state_dir_fault.sh TOOLS DIR readonly|full: the state directory stops taking the
# calibration while the service runs, and a calibration is taken then —
#   readonly: the folder made unwritable (immutable for root, whom permissions do not stop;
#             read-only for anyone else);
#   full:     the folder is a 256 KiB tmpfs (needs root, for the mount) filled up: ENOSPC.
# The journal must say the calibration was accepted but not saved, and why; the calibration
# file on disk stay the old one, byte for byte; the run go on to its end and exit 0.
set -euo pipefail
tools=$1; dir=$2; fault=$3
fail() { echo "state_dir_fault.sh ($fault): $*" >&2; exit 1; }
unlock() {
  if [ "$fault" = full ]; then rm -f "$dir/state/filler"; return; fi
  if [ "$(id -u)" = 0 ]; then chattr -i "$dir/state" 2>/dev/null || true; else chmod u+w "$dir/state" 2>/dev/null || true; fi
}
# (umount fails when a run before this one left the folder unmounted: not an error here.)
cleanup() {
  unlock
  if [ "$fault" = full ]; then umount "$dir/state" 2>/dev/null || true; fi
}
if [ -d "$dir/state" ]; then cleanup; fi
rm -rf "$dir"; mkdir -p "$dir/state"
if [ "$fault" = full ]; then
  [ "$(id -u)" = 0 ] || fail "needs root, to mount a small tmpfs as the state directory"
  mount -t tmpfs -o size=256k,mode=0755 tmpfs "$dir/state" || fail "cannot mount a tmpfs on $dir/state"
fi
"$tools" run --source synth:seed=3 --display none --frames 480 --calibrate-from-start --state-dir "$dir/state" \
  --pid-file "$dir/pid" --stats-json "$dir/stats.json" > "$dir/run.log" 2>&1 &
run=$!
trap 'kill "$run" 2>/dev/null || true; wait "$run" 2>/dev/null; cleanup' EXIT
for _ in $(seq 1 1200); do grep -q "calibration accepted .*saved to" "$dir/run.log" && break; sleep 0.1; done
grep -q "calibration accepted .*saved to" "$dir/run.log" || { cat "$dir/run.log"; fail "the first calibration was not saved"; }
before=$(sha256sum "$dir/state/calibration.eric")
if [ "$fault" = full ]; then
  dd if=/dev/zero of="$dir/state/filler" bs=4k 2>/dev/null || true  # until ENOSPC
elif [ "$(id -u)" = 0 ]; then
  chattr +i "$dir/state"
else
  chmod a-w "$dir/state"
fi
kill -USR1 "$(cat "$dir/pid")"
for _ in $(seq 1 300); do grep -q "calibration accepted but not saved" "$dir/run.log" && break; sleep 0.1; done
unlock
wait "$run" || { cat "$dir/run.log"; fail "the run did not exit 0"; }
cat "$dir/run.log"
why="cannot create a temporary file in $dir/state"
[ "$fault" = full ] && why="No space left on device"
grep -q "calibration accepted but not saved: .*calibration.eric.*$why" "$dir/run.log" ||
  fail "the journal does not say the calibration was not saved, and why ($why)"
[ "$(sha256sum "$dir/state/calibration.eric")" = "$before" ] || fail "the calibration on disk changed"
python3 - "$dir/stats.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
assert s["frames_captured"] == 480, "the run did not go on to its end"
assert s["calibration"] == "calibrated", "not calibrated at the end"
PY
echo "state_dir_fault.sh ($fault): passed"
