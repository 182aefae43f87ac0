#!/usr/bin/env bash
# The Debian packages in a throwaway Debian 12 root (mmdebstrap): install, upgrade (the
# admin's config and the calibration kept), remove (config kept), purge (all gone); with a
# third argument, the tools package of the first version too: installed beside the kiosk
# package, its program runs, and the kiosk's program links no training library.
#
#   tests/deb/test-package.sh build/eriface_0.1.0_amd64.deb build/eriface_0.1.1_amd64.deb \
#       [build/eriface-tools_0.1.0_amd64.deb]
#
# Needs root (chroot). The root with the package's Depends is cached in
# build/deb-test-cache/ (keyed by the Depends line), so a second run takes seconds.
set -euo pipefail
old=$(realpath "$1"); new=$(realpath "$2"); tools=${3:+$(realpath "$3")}
cd "$(dirname "$0")/../.."
[ "$(id -u)" -eq 0 ] || { echo "test-package: needs root (chroot)"; exit 2; }
./scripts/install-missing.sh test-package mmdebstrap >/dev/null

step=""
fail() { echo "test-package: FAILED at step '$step': $*" >&2; exit 1; }
check() { "$@" || fail "check failed: $*"; }

# Depends without versions or alternatives: what the throwaway root needs first.
# With the tools package, its Depends too (but eriface itself, which the test installs).
deps=$( { dpkg-deb -f "$old" Depends; [ -z "$tools" ] || { echo ","; dpkg-deb -f "$tools" Depends; }; } | tr ',' '\n' |
  sed -e 's/|.*//' -e 's/(.*)//' -e 's/ //g' | grep -v -e '^$' -e '^eriface$' | sort -u | paste -sd, -)
cache=build/deb-test-cache
mkdir -p "$cache"
key=$(echo "$deps" | sha256sum | cut -c1-16)
tarball="$cache/root-$key.tar"
if [ ! -f "$tarball" ]; then
  step="make the root"
  echo "test-package: making a Debian 12 root with: $deps"
  mmdebstrap --quiet --variant=apt --include="$deps" bookworm "$tarball" http://deb.debian.org/debian \
    || fail "mmdebstrap"
fi
root=$(mktemp -d /tmp/eriface-debroot.XXXXXX)
trap 'umount "$root/proc" 2>/dev/null || true; rm -rf "$root"' EXIT
tar -C "$root" -xf "$tarball"
mount -t proc proc "$root/proc"
cp "$old" "$new" ${tools:+"$tools"} "$root/tmp/"
in_root() { chroot "$root" "$@"; }

step="install $(basename "$old")"
in_root dpkg -i "/tmp/$(basename "$old")" || fail "dpkg -i"
check test -x "$root/usr/bin/eriface"
check test -f "$root/usr/share/eriface/default.erim"
check test -f "$root/etc/eriface/eriface.toml"
check grep -q '^/etc/eriface/eriface.toml$' "$root/var/lib/dpkg/info/eriface.conffiles"
check in_root getent passwd eriface >/dev/null
groups=$(in_root id -nG eriface)
grep -qw video <<<"$groups" && grep -qw gpio <<<"$groups" || fail "eriface's groups: $groups"
check in_root getent group gpio >/dev/null
[ "$(in_root stat -c "%U %a" /var/lib/eriface)" = "eriface 750" ] || fail "/var/lib/eriface: $(in_root stat -c "%U %a" /var/lib/eriface)"
check test -L "$root/etc/systemd/system/multi-user.target.wants/eriface.service"
# The program runs in the clean root with only its Depends.
info=$(in_root eriface model info /usr/share/eriface/default.erim) || fail "eriface model info: $info"
grep -q "eigen-ERIs: J = " <<<"$info" || fail "eriface model info printed: $info"
in_root systemd-analyze verify /usr/lib/systemd/system/eriface.service 2>&1 | grep -v "^$" || true

if [ -n "$tools" ]; then
  step="install $(basename "$tools")"
  in_root dpkg -i "/tmp/$(basename "$tools")" || fail "dpkg -i"
  check test -x "$root/usr/bin/eriface-tools"
  check test -f "$root/usr/share/doc/eriface-tools/copyright"
  info=$(in_root eriface-tools model info /usr/share/eriface/default.erim) || fail "eriface-tools model info: $info"
  grep -q "eigen-ERIs: J = " <<<"$info" || fail "eriface-tools model info printed: $info"
  # ldd's output is taken whole first: with pipefail, `ldd | grep -q` fails when grep's early
  # exit kills ldd with SIGPIPE.
  libs=$(in_root ldd /usr/bin/eriface-tools) || fail "ldd eriface-tools"
  grep -q libsvm <<<"$libs" || fail "eriface-tools does not link libsvm? ldd said: $libs"
  libs=$(in_root ldd /usr/bin/eriface) || fail "ldd eriface"
  if grep -E "libsvm|libEigen" <<<"$libs"; then fail "the kiosk's eriface links a training library"; fi
  msg=$(in_root eriface train --data x --out y.erim 2>&1) && fail "the kiosk's eriface ran train"
  grep -q "eriface-tools" <<<"$msg" || fail "eriface train said: $msg"
  step="remove $(basename "$tools")"
  in_root dpkg -P eriface-tools || fail "dpkg -P eriface-tools"
  check test ! -e "$root/usr/bin/eriface-tools"
  check test -x "$root/usr/bin/eriface"
fi

step="the admin changes the config, a visitor calibrates"
echo "# changed by the kiosk's admin" >> "$root/etc/eriface/eriface.toml"
cfg=$(sha256sum < "$root/etc/eriface/eriface.toml")
head -c 20508 /dev/urandom > "$root/var/lib/eriface/calibration.eric"
chroot "$root" chown eriface:eriface /var/lib/eriface/calibration.eric
cal=$(sha256sum < "$root/var/lib/eriface/calibration.eric")

step="upgrade to $(basename "$new")"
in_root dpkg -i "/tmp/$(basename "$new")" || fail "dpkg -i (upgrade)"
[ "$(in_root dpkg-query -W -f='${Version}' eriface)" = "$(dpkg-deb -f "$new" Version)" ] || fail "version after upgrade"
[ "$(sha256sum < "$root/etc/eriface/eriface.toml")" = "$cfg" ] || fail "the admin's config was not kept"
[ "$(sha256sum < "$root/var/lib/eriface/calibration.eric")" = "$cal" ] || fail "the calibration was not kept"
check test -L "$root/etc/systemd/system/multi-user.target.wants/eriface.service"

step="remove"
in_root dpkg -r eriface || fail "dpkg -r"
check test ! -e "$root/usr/bin/eriface"
check test -f "$root/etc/eriface/eriface.toml"
check test -f "$root/var/lib/eriface/calibration.eric"

step="purge"
in_root dpkg -P eriface || fail "dpkg -P"
check test ! -e "$root/etc/eriface/eriface.toml"
check test ! -e "$root/var/lib/eriface"
check test ! -e "$root/etc/systemd/system/multi-user.target.wants/eriface.service"
[ "$(in_root dpkg-query -W -f='${db:Status-Status}' eriface 2>/dev/null || echo not-installed)" = "not-installed" ] || fail "still known to dpkg"
echo "test-package: install, upgrade (config and calibration kept), remove and purge passed for $(basename "$old") -> $(basename "$new")"
