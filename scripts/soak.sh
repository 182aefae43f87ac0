#!/usr/bin/env bash
# Soak: the pipeline runs for a long stretch on the synthetic camera (headless display),
# recalibrated by the same signal the button sends every CALIBRATE_EVERY seconds, while its
# resident memory is sampled every 10 s. It passes when the run exits 0 having captured every
# frame and shown each (the render may drop one in a thousand on a loaded host, counted),
# calibrated, allocated nothing on its frame path after warm-up, dropped no vision frame,
# and its memory grew by at most RSS_SLACK_KB, and its open descriptors and threads did not
# change, from a minute after the run started (the
# start-up line "eriface: source"; before it the synthetic camera renders its frames, 180 MB
# over 60-100 s on this machine, which is start-up, not the run).
#
#   scripts/soak.sh [SECONDS] [OUT]      (default 3600 s, OUT build/soak)
#
# The hour is not part of the test command; its ctest `soak.four_minutes` (label soak, run
# alone) is. Uses the
# tools from build/default (or ERIFACE_TOOLS). Writes OUT/stats.json (the run's
# --stats-json), OUT/rss.tsv (every 10 s: seconds, VmRSS kB, open descriptors, threads, the
# statistics line's fps and latency p50 / p99 of its 10 s, and the drops) and OUT/summary.txt;
# scripts/soak-plot.py OUT draws it (OUT/soak.png).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-3600}
out=${2:-build/soak}
bin=${ERIFACE_TOOLS:-./build/default/firmware-app/eriface-tools}
every=${CALIBRATE_EVERY:-60}
slack=${RSS_SLACK_KB:-1024}
# Render drops allowed per thousand frames: 1 for the hour on a quiet machine; the test
# command's four minutes share the host with whatever else runs there and allow 50 (they
# still count every frame as shown or dropped: the accounting is the check).
drops_per_mille=${MAX_RENDER_DROPS_PER_MILLE:-1}
# Vision drops allowed per thousand frames: none for the hour. On this test host the render is
# llvmpipe on the same two cores as the vision thread (29 ms of a 41.7 ms frame on a slow
# day), and a burst of it can hold the vision thread off for a frame: the test command's
# four minutes allow 2 in a thousand (11 frames), counted; the kiosk renders on its GPU.
vision_per_mille=${MAX_VISION_DROPS_PER_MILLE:-0}
# Latency steady: the median of the statistics lines' p99 (each of its own 10 s) after the
# first minute of the run at most this many times the first minute's (the hour: 1.1; the
# histogram's buckets are 19 % wide, so that is "the same bucket"). The test command's four
# minutes share the host and allow 3.
latency_slack=${LATENCY_P99_SLACK:-1.1}
[ -x "$bin" ] || { echo "soak: $bin is missing: build first (cmake --preset default && cmake --build --preset default)" >&2; exit 2; }
rm -rf "$out"
mkdir -p "$out/state"
frames=$((seconds * 24))
"$bin" run --source synth:seed=3 --display headless --frames "$frames" --calibrate-from-start \
  --state-dir "$out/state" --stats-json "$out/stats.json" --pid-file "$out/eriface.pid" > "$out/run.log" 2>&1 &
pid=$!
printf 'seconds\trss_kb\tfds\tthreads\tfps\tlatency_p50_ms\tlatency_p99_ms\tdrops\n' > "$out/rss.tsv"
start=$(date +%s)
started=  # seconds from the launch to the start-up line
calibrations=0
next_cal=$every
while kill -0 "$pid" 2>/dev/null; do
  sleep 10
  now=$(($(date +%s) - start))
  [ -z "$started" ] && grep -q "^eriface: source " "$out/run.log" && started=$now
  rss=$(awk '/^VmRSS:/ {print $2}' "/proc/$pid/status" 2>/dev/null || true)
  threads=$(awk '/^Threads:/ {print $2}' "/proc/$pid/status" 2>/dev/null || true)
  fds=$(ls "/proc/$pid/fd" 2>/dev/null | wc -l || true)
  # The run's last statistics line (every 10 s): the frame rate and the latency quantiles
  # of that interval, the drops so far.
  line=$(grep -E '^eriface: [0-9.]+ fps, ' "$out/run.log" | tail -1 || true)
  fps=$(sed -n 's/^eriface: \([0-9.]*\) fps.*/\1/p' <<<"$line")
  p50=$(sed -n 's/.*latency p50 \([0-9]*\) ms.*/\1/p' <<<"$line")
  p99=$(sed -n 's/.*p99 \([0-9]*\) ms.*/\1/p' <<<"$line")
  drops=$(sed -n 's/.*, \([0-9]*\) drops$/\1/p' <<<"$line")
  [ -n "$rss" ] && [ -n "$threads" ] && [ "$fds" -gt 0 ] && printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$now" "$rss" "$fds" "$threads" "${fps:--}" "${p50:--}" \
    "${p99:--}" "${drops:--}" >> "$out/rss.tsv"
  if [ "$now" -ge "$next_cal" ] && kill -0 "$pid" 2>/dev/null; then
    kill -USR1 "$pid" 2>/dev/null && calibrations=$((calibrations + 1))
    next_cal=$((next_cal + every))
  fi
done
rc=0
wait "$pid" || rc=$?
fail() { echo "soak FAILED: $*" | tee -a "$out/summary.txt" >&2; exit 1; }
: > "$out/summary.txt"
[ "$rc" -eq 0 ] || fail "the run exited $rc (see $out/run.log)"
[ -s "$out/stats.json" ] || fail "no statistics were written"
python3 - "$out" "$slack" "$calibrations" "$frames" "$drops_per_mille" "$vision_per_mille" "${started:-0}" \
  "$latency_slack" <<'EOF' | tee -a "$out/summary.txt"
import json, statistics, sys
out, slack, calibrations, frames = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
per_mille, vision_per_mille, started = int(sys.argv[5]), int(sys.argv[6]), int(sys.argv[7])
latency_slack = float(sys.argv[8])
s = json.load(open(f"{out}/stats.json"))
rows = [l.split("\t") for l in open(f"{out}/rss.tsv").read().split("\n")[1:] if l]
rss = [(int(r[0]), int(r[1])) for r in rows]
fds = [(int(r[0]), int(r[2])) for r in rows]
threads = [(int(r[0]), int(r[3])) for r in rows]
warm = started + 60  # a minute into the run
after = [kb for t, kb in rss if t >= warm]
growth = (max(after) - after[0]) if len(after) > 1 else 0
print(f"frames captured {s['frames_captured']} of {frames}, displayed {s['frames_displayed']}, fps {s['fps']['capture']:.2f}")
print(f"drops: vision {s['dropped']['vision']}, render {s['dropped']['render']}; allocations after warm-up {s['allocations_after_warmup']}")
print(f"latency p50 {s['latency_ms']['p50']:.1f} ms, p99 {s['latency_ms']['p99']:.1f} ms; calibration {s['calibration']}, {calibrations} recalibration signals")
print(f"memory: {rss[0][1] if rss else 0} kB at {rss[0][0] if rss else 0} s, the run started at {started} s, "
      f"growth after {warm} s {growth} kB (at most {slack})")
bad = []
# Every frame captured, and each shown or counted as a vision or a render drop; the render
# (llvmpipe here, 17-29 ms of the 41.7 ms a frame has) may miss `per_mille` frames in a
# thousand, the vision thread `vision_per_mille`.
render_budget = max(1, frames * per_mille // 1000)
vision_budget = frames * vision_per_mille // 1000
if s["frames_captured"] != frames:
    bad.append("not every frame was captured")
if s["frames_displayed"] + s["dropped"]["render"] + s["dropped"]["vision"] != s["frames_captured"]:
    bad.append("frames were neither shown nor counted as dropped")
if s["dropped"]["render"] > render_budget:
    bad.append(f"{s['dropped']['render']} render drops (at most {render_budget})")
if s["allocations_after_warmup"] != 0:
    bad.append("the frame path allocated after warm-up")
if s["dropped"]["vision"] > vision_budget:
    bad.append(f"{s['dropped']['vision']} vision drops (at most {vision_budget})")
if s["calibration"] != "calibrated":
    bad.append("not calibrated at the end")
fds_after = sorted({n for t, n in fds if t >= warm})
threads_after = sorted({n for t, n in threads if t >= warm})
print(f"open descriptors after {warm} s: {fds_after}; threads: {threads_after}")
if len(fds_after) > 1:
    bad.append(f"the open descriptors changed: {fds_after}")
if len(threads_after) > 1:
    bad.append(f"the thread count changed: {threads_after}")
if len(after) < 2:
    bad.append(f"the run was too short to judge its memory (no two samples after {warm} s)")
if growth > slack:
    bad.append(f"memory grew by {growth} kB")
# Latency steady: the statistics lines' p99, each of its own 10 s (sampled every 10 s).
p99 = [(int(r[0]), float(r[6])) for r in rows if r[6] != "-"]
first = [v for t, v in p99 if started < t <= started + 60]
later = [v for t, v in p99 if t > started + 60]
if first and later:
    f, l = statistics.median(first), statistics.median(later)
    print(f"latency p99 of each 10 s: first minute median {f:.0f} ms; after it median {l:.0f} ms, "
          f"highest {max(later):.0f} ms (at most {latency_slack:g} x the first minute's median)")
    if l > latency_slack * f:
        bad.append(f"the latency p99 grew: median {l:.0f} ms after the first minute, {f:.0f} ms in it")
if bad:
    print("soak FAILED: " + "; ".join(bad))
    sys.exit(1)
print("soak passed")
EOF
