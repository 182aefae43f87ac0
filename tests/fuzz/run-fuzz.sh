#!/usr/bin/env bash
# One fuzz target as a test: the kept regressions first (each must pass), then fuzzing for
# SECONDS from the seed corpus (a working copy in WORK, so the tree's corpus stays as it is).
# A finding fails the test; libFuzzer leaves the input as WORK/crash-* (or leak-, timeout-):
# copy it into tests/fuzz/regressions/NAME once the bug it shows is fixed.
#   run-fuzz.sh TARGET SECONDS CORPUS REGRESSIONS WORK [extra libFuzzer flags]
set -euo pipefail
target=$1 seconds=$2 corpus=$3 regressions=$4 work=$5
shift 5
mkdir -p "$work/corpus"
shopt -s nullglob
kept=("$regressions"/*)
if ((${#kept[@]})); then
  echo "run-fuzz: ${#kept[@]} regression inputs"
  "$target" -rss_limit_mb=2048 "${kept[@]}"
fi
# A dictionary of the format's tokens, where there is one (tests/fuzz/NAME.dict).
dict=$(dirname "$0")/$(basename "$target").dict
[ -f "$dict" ] && set -- -dict="$dict" "$@"
exec "$target" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=262144 -print_final_stats=1 \
  -artifact_prefix="$work/" "$@" "$work/corpus" "$corpus"
