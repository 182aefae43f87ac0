#!/usr/bin/env bash
# Programs the tests run but the project does not install on the machine, from Debian's
# packages (downloaded with apt-get and only the program extracted: no service is set up):
#   prometheus-node-exporter  usr/bin/prometheus-node-exporter (tests/cli/metrics.sh scrapes
#                             the service's textfile through it, as a fleet's Prometheus would)
# Output: build/test-tools/ (cached; delete it to fetch again).
set -euo pipefail
cd "$(dirname "$0")/.."
out=build/test-tools
[ -x "$out/prometheus-node-exporter" ] && exit 0
cache=build/deb-cache
mkdir -p "$cache" "$out"
( cd "$cache" && { ls prometheus-node-exporter_*.deb >/dev/null 2>&1 || apt-get download prometheus-node-exporter; } )
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
dpkg-deb -x "$(ls "$cache"/prometheus-node-exporter_*.deb | head -1)" "$tmp"
cp "$tmp/usr/bin/prometheus-node-exporter" "$out/"
echo "test tools: $("$out/prometheus-node-exporter" --version 2>&1 | head -1)"
