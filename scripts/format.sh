#!/usr/bin/env bash
# House rule: the C++ sources are formatted by clang-format with the project's .clang-format.
#
#   scripts/format.sh           # formats every source in place
#   scripts/format.sh --check   # lists the files that are not formatted; exit 1 if any
set -euo pipefail
cd "$(dirname "$0")/.."
cf=${CLANG_FORMAT:-clang-format}
command -v "$cf" >/dev/null || { echo "format: $cf not found (scripts/install-deps.sh installs clang-format)" >&2; exit 2; }
mapfile -t files < <(find core platform firmware-app tests \( -name '*.cpp' -o -name '*.hpp' -o -name '*.h' \) -not -path 'tests/data/*' | sort)
if [ "${1:-}" = "--check" ]; then
  bad=0
  for f in "${files[@]}"; do
    if ! "$cf" --dry-run --Werror "$f" >/dev/null 2>&1; then echo "format: $f is not formatted (scripts/format.sh)"; bad=1; fi
  done
  exit $bad
fi
"$cf" -i "${files[@]}"
