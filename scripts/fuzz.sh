#!/usr/bin/env bash
# The long fuzzing run (the test command gives each target ERIFACE_FUZZ_SECONDS, 20 s):
# builds the "fuzz" preset (clang, ASan + UBSan) and runs every libFuzzer target until it has
# FUZZ_RUNS executions in total (default 10 million) from its seed corpus and its kept
# regressions, in build/fuzz/long/NAME. The count is kept there (`executions`, and one line
# per run in `log`), so a run stopped by FUZZ_SECONDS or by hand goes on where it stopped the
# next time, with the corpus it had grown (stop one with SIGINT, Ctrl-C: libFuzzer then
# prints the count; not SIGSTOP: the input in flight would come back as a false timeout-*). A finding stops that target and leaves its input
# there as crash-* (or leak-, timeout-, oom-); fix the bug, then keep the input in
# tests/fuzz/regressions/NAME.
#   scripts/fuzz.sh [TARGET...]        (default: all; FUZZ_RUNS=N to change the total,
#                                       FUZZ_SECONDS=S to stop each target after S seconds)
#   scripts/fuzz.sh --status           (the totals so far)
# FUZZ_TIMEOUT=S (default 10) is a single input's time limit: beside other work at idle
# priority (chrt -i 0) give it minutes, or a starved process reports a false timeout-* (an
# 81 KB model that decodes in 0.1 s did so after 10 s without the CPU).
# At this machine's rates (executions per second: fap 2,600, model 1,200, calibration
# 25,000, config 13,000, points 9,500, v4l2 600, cascade_xml 390 on its grown corpus:
# OpenCV's parse runs in a checking child process kept for the run) 10 million take from
# 7 minutes to 7 hours a target.
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${FUZZ_RUNS:-10000000}
if [ "${1:-}" = --status ]; then
  for d in build/fuzz/long/*/; do
    t=$(basename "$d")
    printf '%-18s %12s of %s\n' "$t" "$(cat "$d/executions" 2>/dev/null || echo 0)" "$runs"
  done
  exit 0
fi
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz
targets=("$@")
if ! ((${#targets[@]})); then
  for t in build/fuzz/tests/fuzz/fuzz_*; do [ -x "$t" ] && targets+=("$(basename "$t")"); done
fi
seconds=${FUZZ_SECONDS:-0}
for t in "${targets[@]}"; do
  work=build/fuzz/long/$t
  mkdir -p "$work"
  done_so_far=$(cat "$work/executions" 2>/dev/null || echo 0)
  left=$((runs - done_so_far))
  if ((left <= 0)); then
    echo "== $t: $done_so_far executions already, nothing left to run"
    continue
  fi
  echo "== $t: $left executions ($done_so_far so far)"
  rc=0
  tests/fuzz/run-fuzz.sh "build/fuzz/tests/fuzz/$t" "$seconds" "tests/fuzz/corpus/$t" "tests/fuzz/regressions/$t" \
    "$work" -runs="$left" -timeout="${FUZZ_TIMEOUT:-10}" >"$work/last.txt" 2>&1 || rc=$?
  grep -E "^#[0-9]+ *DONE|stat::number_of_executed_units|ERROR|SUMMARY|artifact" "$work/last.txt" || true
  n=$(sed -n 's/^stat::number_of_executed_units: *//p' "$work/last.txt" | tail -1)
  n=${n:-0}
  echo "$((done_so_far + n))" >"$work/executions"
  echo "$(date -u +%FT%TZ) +$n total $((done_so_far + n)) exit $rc" >>"$work/log"
  # 72: libFuzzer's exit when interrupted (Ctrl-C, SIGINT): the count so far is kept.
  [ "$rc" -ne 72 ] || { echo "fuzz.sh: $t interrupted after $n executions; run it again to go on" >&2; exit 130; }
  [ "$rc" -eq 0 ] || { echo "fuzz.sh: $t found a bug (exit $rc): see $work/last.txt" >&2; exit 1; }
done
