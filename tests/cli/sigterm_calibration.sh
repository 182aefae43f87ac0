#!/usr/bin/env bash
# sigterm_calibration.sh TOOLS DIR: SIGTERM while a calibration is being taken, at six
# moments from at once to after it has been accepted. Each run must stop cleanly (exit 0,
# "stopping on SIGTERM"), and the calibration on disk must be whole every time: the old one
# byte for byte, or a new one that the next start loads. Both must happen (the early
# SIGTERMs keep the old file, the late ones save the new), so both paths are exercised.
set -euo pipefail
tools=$1; dir=$2
fail() { echo "sigterm_calibration.sh: $*" >&2; exit 1; }
rm -rf "$dir"; mkdir -p "$dir/state"
"$tools" run --source synth:seed=4 --display none --frames 60 --calibrate-from-start --state-dir "$dir/state" \
  > "$dir/first.log" 2>&1 || { cat "$dir/first.log"; fail "the first calibration run failed"; }
[ -s "$dir/state/calibration.eric" ] || fail "no first calibration"
kept=0; replaced=0
for delay in 0 0.3 0.6 1.2 1.8 2.4; do
  old=$(sha256sum < "$dir/state/calibration.eric")
  log="$dir/run-$delay.log"
  "$tools" run --source synth:seed=3 --display none --frames 200 --state-dir "$dir/state" --pid-file "$dir/pid" \
    > "$log" 2>&1 &
  run=$!
  for _ in $(seq 1 1200); do grep -q "^eriface: source " "$log" && break; sleep 0.1; done
  kill -USR1 "$run"
  sleep "$delay"
  kill -TERM "$run"
  rc=0; wait "$run" || rc=$?
  [ "$rc" = 0 ] || { cat "$log"; fail "SIGTERM $delay s into a calibration: exit $rc"; }
  grep -q "stopping on SIGTERM" "$log" || { cat "$log"; fail "SIGTERM $delay s in: not said"; }
  "$tools" run --source synth:seed=3 --display none --frames 3 --state-dir "$dir/state" > "$dir/check.log" 2>&1 ||
    { cat "$dir/check.log"; fail "the start after SIGTERM $delay s in failed"; }
  grep -q "calibration loaded from $dir/state/calibration.eric" "$dir/check.log" ||
    { cat "$dir/check.log"; fail "SIGTERM $delay s into a calibration left a file the next start does not load"; }
  if [ "$(sha256sum < "$dir/state/calibration.eric")" = "$old" ]; then kept=$((kept + 1)); else replaced=$((replaced + 1)); fi
  echo "SIGTERM $delay s after SIGUSR1: exit 0, calibration $([ "$(sha256sum < "$dir/state/calibration.eric")" = "$old" ] && echo kept || echo replaced), loads at the next start"
done
[ "$kept" -ge 1 ] || fail "no SIGTERM came before the calibration was accepted"
[ "$replaced" -ge 1 ] || fail "no calibration accepted before the SIGTERM was saved"
echo "sigterm_calibration.sh: passed ($kept kept, $replaced replaced)"
