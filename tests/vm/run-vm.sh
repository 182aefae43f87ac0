#!/usr/bin/env bash
# Boots the kiosk VM (qemu, software emulation) on the parts build-vm.sh made, follows the
# serial console, takes a screendump when the guest asks, and prints a summary.
#   tests/vm/run-vm.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/../.."
cache=$(realpath build/vm-cache)
out=${1:-build/vm-out}
mkdir -p "$out"; out=$(realpath "$out")
K=$(cat "$cache/kernel-version")
mon="$out/monitor.sock"; log="$out/serial.log"
rm -f "$mon" "$log" "$out"/*.ppm "$out"/*.png
start=$(date +%s)
qemu-system-x86_64 -m 2048 -smp 2 -accel tcg -nographic -no-reboot \
  -kernel "$cache/kernel-$K/root/boot/vmlinuz-$K" -initrd "$cache/initrd-$K.img" \
  -append "console=ttyS0 panic=-1 loglevel=4 root=/dev/vda" \
  -drive "file=$cache/rootfs.ext4,format=raw,if=virtio,snapshot=on" \
  -vga std -monitor "unix:$mon,server,nowait" -serial "file:$log" -display none </dev/null >/dev/null 2>&1 &
qemu=$!
trap 'kill $qemu 2>/dev/null || true' EXIT
monitor() { python3 - "$mon" "$1" <<'PY'
import socket, sys, time
s = socket.socket(socket.AF_UNIX); s.connect(sys.argv[1]); s.recv(4096)
s.sendall((sys.argv[2] + "\n").encode()); time.sleep(1); s.close()
PY
}
shots=0
deadline=$((start + ${ERIFACE_VM_TIMEOUT:-900}))
while kill -0 $qemu 2>/dev/null && [ "$(date +%s)" -lt $deadline ]; do
  sleep 2
  if [ -f "$log" ] && grep -q "VMTEST: screen" "$log" && [ $shots -eq 0 ]; then
    monitor "screendump $out/screen.ppm"; shots=1
  fi
  if [ -f "$log" ] && grep -q "VMTEST: done" "$log"; then break; fi
done
end=$(date +%s)
kill $qemu 2>/dev/null || true
[ -f "$out/screen.ppm" ] && python3 "$(dirname "$0")/ppm2png.py" "$out/screen.ppm" "$out/screen.png"
echo "vm: $((end - start)) s; serial log $log"
grep "VMTEST" "$log" || { echo "vm: the guest reported nothing (see $log)"; exit 1; }
