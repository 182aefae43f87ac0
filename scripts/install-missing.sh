#!/usr/bin/env bash
# Installs those of the given Debian packages that are not installed yet (apt-get update
# first, only then). The project's scripts all install through it.
#
#   scripts/install-missing.sh WHO PACKAGE[:ARCH] ...
#
# A name without :ARCH counts only when installed for this machine's architecture (or as
# arch: all): a foreign copy (libopencv-dev:arm64 from a cross build) is not the native one.
# Works as root or through sudo.
set -euo pipefail
who=$1; shift
native=$(dpkg --print-architecture)
missing=()
for p in "$@"; do
  name=${p%%:*}
  arch=$native
  [ "$name" = "$p" ] || arch=${p#*:}
  # Every installed instance of the name, one line per architecture.
  { dpkg-query -W -f='${Status} ${Architecture}\n' "$name" 2>/dev/null || true; } |
    grep -Eq "^install ok installed ($arch|all)$" || missing+=("$name:$arch")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "$who: all $# packages already installed"
  exit 0
fi
if [ "$(id -u)" -eq 0 ]; then SUDO=""; else SUDO="sudo"; fi
echo "$who: installing ${missing[*]}"
$SUDO env DEBIAN_FRONTEND=noninteractive apt-get update -q
$SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
