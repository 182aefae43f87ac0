#!/usr/bin/env bash
# wall_clock_jump.sh TOOLS DIR: the wall clock jumps while the service runs (NTP's first
# sync on a kiosk without an RTC moves it by years; an operator sets it by hand) and nothing
# notices: every interval the program keeps (capture pacing, latency, smoothing, the
# calibration's hold, the watchdog, the statistics' period) is on CLOCK_MONOTONIC.
# libfaketime (Debian's faketime package) moves CLOCK_REALTIME for the process only, not
# CLOCK_MONOTONIC: an hour back 4 s into a 20 s run on the synthetic camera, a day ahead
# 6 s later, a calibration requested between the two. The run must capture and account for
# every frame at the camera's rate, drop no frame in vision, keep its latency, and end
# calibrated, exactly as without the jumps.
set -euo pipefail
tools=$1; dir=$2
fail() { echo "wall_clock_jump.sh: $*" >&2; exit 1; }
lib=$(ls /usr/lib/*/faketime/libfaketimeMT.so.1 2>/dev/null | head -1 || true)
[ -n "$lib" ] || fail "libfaketime is missing: scripts/install-deps.sh installs Debian's faketime"
rm -rf "$dir"; mkdir -p "$dir/state"
echo "+0" > "$dir/offset"
fake=(env LD_PRELOAD="$lib" FAKETIME_TIMESTAMP_FILE="$dir/offset" FAKETIME_NO_CACHE=1 DONT_FAKE_MONOTONIC=1)
# The mechanism itself: a process under it sees the file's offset at once.
wall() { "${fake[@]}" date +%s; }
"${fake[@]}" "$tools" run --source synth:seed=3 --display none --frames 480 --state-dir "$dir/state" \
  --stats-json "$dir/stats.json" --pid-file "$dir/eriface.pid" > "$dir/run.log" 2>&1 &
run=$!
trap 'kill "$run" 2>/dev/null || true' EXIT
# The synthetic camera renders its frames first: wait for the start.
for _ in $(seq 1 1200); do grep -q "^eriface: source " "$dir/run.log" && break; sleep 0.1; done
grep -q "^eriface: source " "$dir/run.log" || { cat "$dir/run.log"; fail "the run did not start"; }
sleep 4
echo "-3600" > "$dir/offset"
back=$(( $(date +%s) - $(wall) ))
[ "$back" -ge 3590 ] && [ "$back" -le 3610 ] || fail "libfaketime did not move the clock back (off by $back s)"
sleep 2
kill -USR1 "$run"  # a calibration, with the clock an hour behind
sleep 4
echo "+86400" > "$dir/offset"
ahead=$(( $(wall) - $(date +%s) ))
[ "$ahead" -ge 86390 ] && [ "$ahead" -le 86410 ] || fail "libfaketime did not move the clock ahead (off by $ahead s)"
rc=0
wait "$run" || rc=$?
trap - EXIT
cat "$dir/run.log"
[ "$rc" -eq 0 ] || fail "the run exited $rc"
python3 - "$dir/stats.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print(f"captured {s['frames_captured']}, shown {s['frames_displayed']}, drops vision {s['dropped']['vision']} "
      f"render {s['dropped']['render']}, fps {s['fps']['capture']:.2f}, latency p99 {s['latency_ms']['p99']:.1f} ms, "
      f"{s['calibration']}")
bad = []
if s["frames_captured"] != 480: bad.append("not every frame was captured")
if s["frames_displayed"] + s["dropped"]["render"] + s["dropped"]["vision"] != s["frames_captured"]:
    bad.append("frames were neither shown nor counted")
if s["dropped"]["vision"] > 1: bad.append(f"{s['dropped']['vision']} vision drops")
if s["fps"]["capture"] < 23.0: bad.append(f"capture at {s['fps']['capture']:.2f} fps")
if s["latency_ms"]["p99"] > 250: bad.append(f"latency p99 {s['latency_ms']['p99']:.1f} ms")
if s["calibration"] != "calibrated": bad.append("not calibrated at the end")
if bad:
    sys.exit("wall_clock_jump.sh: " + "; ".join(bad))
PY
echo "wall_clock_jump.sh: passed (the clock moved an hour back and a day ahead)"
