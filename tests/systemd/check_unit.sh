#!/usr/bin/env bash
# check_unit.sh UNIT BINARY MAX_EXPOSURE: `systemd-analyze verify` passes on the unit (with
# ExecStart pointed at the built binary), and `systemd-analyze security --offline` rates
# its exposure at most MAX_EXPOSURE.
set -euo pipefail
unit=$1 bin=$2 max=$3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
sed "s|/usr/bin/eriface|$bin|" "$unit" > "$tmp/eriface.service"
if ! out=$(systemd-analyze verify "$tmp/eriface.service" 2>&1) || [ -n "$out" ]; then
  echo "systemd-analyze verify: $out"; exit 1
fi
sec=$(systemd-analyze security --offline=true "$tmp/eriface.service" 2>&1 | grep "Overall exposure level")
echo "$sec"
level=$(sed -E 's/.*: ([0-9.]+) .*/\1/' <<<"$sec")
awk -v l="$level" -v m="$max" 'BEGIN { exit !(l <= m) }' || { echo "exposure $level is above $max"; exit 1; }
