#!/usr/bin/env bash
# The test of the kiosk VM test: with the button press left out (ERIFACE_VM_BREAK=button)
# it must fail, and say so at the 'button' step; with the guest kernel crashed before the
# restart step (ERIFACE_VM_BREAK=panic) it must boot a fresh guest once more, then fail
# naming the guest's own reboot. Run it after changing tests/vm/ (about 12 minutes here);
# it is not in the test command, which keeps to its hour.
#   tests/vm/vm-test-break.sh [OUT]     # OUT defaults to build/vm-test-break
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-build/vm-test-break}
if ERIFACE_VM_BREAK=button tests/vm/vm-test.sh "$out" > "$out.log" 2>&1; then
  echo "vm-test-break: the VM test passed with the button press left out" >&2
  exit 1
fi
if ! grep -q "vm test FAILED: step 'button' failed" "$out.log"; then
  cat "$out.log" >&2
  echo "vm-test-break: the VM test without the button press did not fail at the button step" >&2
  exit 1
fi
grep "vm test FAILED" "$out.log"
if ERIFACE_VM_BREAK=panic tests/vm/vm-test.sh "$out-panic" > "$out-panic.log" 2>&1; then
  echo "vm-test-break: the VM test passed with the guest kernel crashed" >&2
  exit 1
fi
if ! grep -q "vm-test: the guest kernel faulted in that run" "$out-panic.log" ||
  ! grep -q "vm test FAILED: the guest rebooted by itself during boot 1" "$out-panic.log"; then
  cat "$out-panic.log" >&2
  echo "vm-test-break: the VM test with the guest kernel crashed did not run again and fail naming the reboot" >&2
  exit 1
fi
grep "guest kernel faulted\|vm test FAILED" "$out-panic.log"
echo "vm-test-break: it failed where it should"
