#!/usr/bin/env bash
# metrics.sh TOOLS EXPORTER DIR: the statistics for Prometheus ([stats] prometheus_file),
# scraped through Debian's node-exporter as a fleet's Prometheus would.
#  1. While a 20 s run on the synthetic camera writes the file every second, node-exporter
#     (its textfile collector alone, on a loopback port) serves the eriface_* metrics with
#     no scrape error, and the frame counter grows from one scrape to the next.
#     Then the folder stops being writable (immutable for root, read-only for others) for
#     3 s: the journal says once that the metrics are not written, and again when they are.
#  2. At the end the file says eriface_up 0 and its counts are those of --stats-json.
#  3. A prometheus_file that is a folder is refused at start, naming the key.
set -euo pipefail
tools=$1; exporter=$2; dir=$3
fail() { echo "metrics.sh: $*" >&2; exit 1; }
[ -x "$exporter" ] || fail "$exporter is missing: scripts/fetch-test-tools.sh fetches it"
rm -rf "$dir"; mkdir -p "$dir/tf"
printf '[stats]\njournal_interval_s = 1\nprometheus_file = "%s"\n' "$dir/tf/eriface.prom" > "$dir/run.toml"
port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
"$exporter" --web.listen-address="127.0.0.1:$port" --collector.disable-defaults --collector.textfile \
  --collector.textfile.directory="$dir/tf" > "$dir/exporter.log" 2>&1 &
exporter_pid=$!
"$tools" run --config "$dir/run.toml" --source synth:seed=3 --display none --frames 480 --calibrate-from-start \
  --state-dir "$dir/state" --stats-json "$dir/stats.json" > "$dir/run.log" 2>&1 &
run=$!
lock() { if [ "$(id -u)" = 0 ]; then chattr "$1" "$dir/tf"; elif [ "$1" = +i ]; then chmod a-w "$dir/tf"; else chmod u+w "$dir/tf"; fi; }
trap 'lock -i 2>/dev/null; kill "$exporter_pid" "$run" 2>/dev/null || true' EXIT
scrape() {
  python3 - "$port" "$1" <<'PY'
import sys, urllib.request
port, out = sys.argv[1], sys.argv[2]
body = urllib.request.urlopen(f"http://127.0.0.1:{port}/metrics", timeout=5).read().decode()
open(out, "w").write(body)
PY
}
value() { awk -v k="$1" '$1 == k {print $2}' "$2"; }
# The synthetic camera renders its frames first (a minute on a loaded host): wait for the start.
for _ in $(seq 1 1200); do grep -q "^eriface: source " "$dir/run.log" && [ -s "$dir/tf/eriface.prom" ] && break; sleep 0.1; done
grep -q "^eriface: source " "$dir/run.log" || { cat "$dir/run.log"; fail "the run did not start"; }
sleep 5; scrape "$dir/scrape1.txt"
sleep 3; scrape "$dir/scrape2.txt"
[ "$(value node_textfile_scrape_error "$dir/scrape2.txt")" = 0 ] || { cat "$dir/exporter.log"; fail "node-exporter could not read the file"; }
for m in eriface_up eriface_fps eriface_latency_p99_seconds eriface_frames_captured_total eriface_camera_up \
  eriface_calibrated eriface_face_tracked 'eriface_frames_dropped_total{stage="vision"}' \
  'eriface_calibrations_total{result="accepted"}' eriface_camera_losses_total; do
  [ -n "$(value "$m" "$dir/scrape2.txt")" ] || fail "$m is not served"
done
a=$(value eriface_frames_captured_total "$dir/scrape1.txt"); b=$(value eriface_frames_captured_total "$dir/scrape2.txt")
echo "frames captured: $a, then $b 3 s later; fps $(value eriface_fps "$dir/scrape2.txt")"
[ "$b" -gt "$a" ] || fail "the frame counter did not grow between two scrapes ($a, then $b)"
[ "$(value eriface_up "$dir/scrape2.txt")" = 1 ] || fail "eriface_up is not 1 while running"
[ "$(value eriface_camera_up "$dir/scrape2.txt")" = 1 ] || fail "the camera is not up"
grep -q '^eriface_info{model="[^"]*/default.erim",version="[0-9.]*"} 1$' "$dir/scrape2.txt" || fail "no eriface_info"
lock +i; sleep 3; lock -i; sleep 2
[ "$(grep -c 'metrics not written (\[stats\] prometheus_file)' "$dir/run.log")" = 1 ] ||
  { cat "$dir/run.log"; fail "an unwritable metrics folder was not said once in the journal"; }
grep -q "metrics: $dir/tf/eriface.prom written again" "$dir/run.log" || fail "the metrics were not said to be written again"
wait "$run" || { cat "$dir/run.log"; fail "the run failed"; }

# 2. The last file: stopped, with the run's final counts.
python3 - "$dir/stats.json" "$dir/tf/eriface.prom" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
m = {}
for line in open(sys.argv[2]):
    if line.startswith("#"):
        continue
    k, v = line.rsplit(" ", 1)
    m[k] = float(v)
print("final file:", {k: v for k, v in m.items() if "total" in k or k == "eriface_up"})
assert m["eriface_up"] == 0, "eriface_up is not 0 after the stop"
assert m["eriface_frames_captured_total"] == s["frames_captured"], "frames captured differ from --stats-json"
assert m["eriface_frames_shown_total"] == s["frames_displayed"], "frames shown differ from --stats-json"
assert m['eriface_frames_dropped_total{stage="vision"}'] == s["dropped"]["vision"]
assert m['eriface_frames_dropped_total{stage="render"}'] == s["dropped"]["render"]
assert m['eriface_calibrations_total{result="accepted"}'] == 1, "one calibration was accepted"
assert m["eriface_calibrated"] == (1 if s["calibration"] == "calibrated" else 0)
PY

# 3. A folder where the file should be.
mkdir -p "$dir/folder.prom"
printf '[stats]\nprometheus_file = "%s"\n' "$dir/folder.prom" > "$dir/bad.toml"
rc=0
"$tools" run --config "$dir/bad.toml" --source synth:seed=3 --display none --frames 24 --state-dir "$dir/state" \
  > "$dir/bad.log" 2>&1 || rc=$?
[ "$rc" = 2 ] || { cat "$dir/bad.log"; fail "a folder as prometheus_file gave exit $rc, not 2"; }
grep -q "\[stats\] prometheus_file $dir/folder.prom: is a folder" "$dir/bad.log" || { cat "$dir/bad.log"; fail "the message does not name the key"; }
echo "metrics.sh: passed"
