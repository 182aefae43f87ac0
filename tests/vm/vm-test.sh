#!/usr/bin/env bash
# The kiosk VM system test, end to end: builds the project and its .deb, builds the VM from
# Debian packages (cached in ${ERIFACE_VM_CACHE:-~/.cache/eriface-vm}), boots it, runs the
# scenario (tests/vm/scenario.sh) and prints the summary; exits 1 naming the step that did
# not happen.
#   tests/vm/vm-test.sh [OUT]          (default build/vm-test)
#   ERIFACE_VM_BREAK=button|stall ...  leave one step out on purpose: the test must fail
#   ERIFACE_VM_BREAK=panic ...         crash the guest kernel (sysrq) before the restart step:
#                                      run twice (the second boot of the image too), then fail
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
cd "$here/../.."
out=${1:-build/vm-test}
t0=$(date +%s)
cmake --preset default >/dev/null
cmake --build --preset default --target eriface eriface-tools eriface-vm-feeder >/dev/null
./scripts/build-deb.sh amd64 >/dev/null
deb=$(ls -t build/eriface_*_amd64.deb | head -1)
"$here/build-vm.sh" "$deb"
rm -rf "$out"; mkdir -p "$out/share/bin" "$out/share/results"
out=$(realpath "$out")
cp build/default/tests/eriface-vm-feeder "$out/share/bin/"
cp "$here/scenario.sh" "$out/share/"
# The person in front of the camera: seed 201, one of the identities the default model's
# evaluation keeps out of its training (scripts/train-default-model.sh).
build/default/firmware-app/eriface-tools synth --seed 201 --frames 360 --out "$out/share/synth" >/dev/null
python3 "$here/vmtest.py" prepare "$out/share/synth" "$out/share"
# The avatar the installer sets at the restart step: a VALID avatar from the shared data
# (ERIFACE_SHARED, default ../shared; copied into the test's share folder only), else the
# built-in head exported as glTF.
valid="${ERIFACE_SHARED:-../shared}/avatars/Hispanic_F_2_Casual.glb"
if [ -f "$valid" ]; then
  cp "$valid" "$out/share/avatar.glb"
else
  build/default/firmware-app/eriface avatar export --out "$out/share/avatar.glb" >/dev/null
fi
case ${ERIFACE_VM_BREAK:-} in
  "") ;;
  button|stall) touch "$out/share/break-${ERIFACE_VM_BREAK}"; echo "vm-test: leaving out the ${ERIFACE_VM_BREAK} on purpose" ;;
  panic) touch "$out/share/break-panic"; echo "vm-test: crashing the guest kernel before the restart step on purpose" ;;
  *) echo "vm-test: ERIFACE_VM_BREAK must be button, stall or panic" >&2; exit 2 ;;
esac
# A run the guest kernel itself broke (a fault of Debian 12's 6.1 on the serial console, seen
# now and then under emulation as slab corruption at a service start) is run once more on a
# fresh boot of the clean image, saying so; its results are kept in OUT/attempt1. Any other
# failure, or a second one, fails the test. ERIFACE_VM_ATTEMPTS=1 never runs it again.
attempts=${ERIFACE_VM_ATTEMPTS:-2}
attempt=1
while :; do
  echo "vm-test: booting the kiosk VM (software emulation; the scenario takes about 4 minutes)"
  "$here/run-vm.sh" "$out"
  python3 "$here/vmtest.py" check "$out" && rc=0 || rc=$?
  if [ $rc -eq 0 ] || [ ! -s "$out/kernel-fault.txt" ] || [ $attempt -ge "$attempts" ]; then break; fi
  keep="$out/attempt$attempt"
  rm -rf "$keep"; mkdir -p "$keep"
  mv "$out/share/results" "$out/serial.log" "$out/kernel-fault.txt" "$keep/"
  mv "$out"/screen*.p[np][gm] "$keep/" 2>/dev/null || true
  mkdir -p "$out/share/results"
  echo "vm-test: the guest kernel faulted in that run ($(head -1 "$keep/kernel-fault.txt"));" \
    "booting a fresh guest once more (that run's results kept in $keep)"
  attempt=$((attempt + 1))
done
echo "vm-test: $(( $(date +%s) - t0 )) s in all; serial log $out/serial.log, results $out/share/results"
exit $rc
