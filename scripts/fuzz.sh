#!/usr/bin/env bash
# The long fuzzing run (the test command gives each target ERIFACE_FUZZ_SECONDS, 20 s):
# builds the "fuzz" preset (clang, ASan + UBSan) and runs every libFuzzer target for
# FUZZ_RUNS executions (default 10 million) from its seed corpus and its kept regressions,
# in build/fuzz/long/NAME. A finding stops that target and leaves its input there as crash-*
# (or leak-, timeout-, oom-); fix the bug, then keep the input in tests/fuzz/regressions/NAME.
#   scripts/fuzz.sh [TARGET...]        (default: all; FUZZ_RUNS=N to change the count,
#                                       FUZZ_SECONDS=S to stop each target after S seconds)
# At this machine's rates (executions per second: fap 2,600, model 1,200, calibration
# 25,000, config 13,000, v4l2 600, cascade_xml 50: OpenCV's parse runs in a child process
# per input) 10 million take from 7 minutes to 4.6 hours a target, days for cascade_xml.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz
runs=${FUZZ_RUNS:-10000000}
targets=("$@")
if ! ((${#targets[@]})); then
  for t in build/fuzz/tests/fuzz/fuzz_*; do [ -x "$t" ] && targets+=("$(basename "$t")"); done
fi
seconds=${FUZZ_SECONDS:-0}
for t in "${targets[@]}"; do
  echo "== $t: $runs executions"
  tests/fuzz/run-fuzz.sh "build/fuzz/tests/fuzz/$t" "$seconds" "tests/fuzz/corpus/$t" "tests/fuzz/regressions/$t" \
    "build/fuzz/long/$t" -runs="$runs" 2>&1 | grep -E "^#[0-9]+ *DONE|stat::number_of_executed_units|ERROR|SUMMARY|artifact" || true
  [ "${PIPESTATUS[0]}" -eq 0 ] || { echo "fuzz.sh: $t found a bug: see build/fuzz/long/$t" >&2; exit 1; }
done
