#!/usr/bin/env bash
# Boots the kiosk VM (qemu, software emulation) on the parts build-vm.sh made, with OUT/share
# as the guest's /mnt/vmtest; follows the serial console, takes a screendump of the display
# whenever the guest asks ("VMTEST: screen NAME"), lets the guest reboot itself, and returns
# when the guest powers off (or after ERIFACE_VM_TIMEOUT seconds, default 900).
#   tests/vm/run-vm.sh OUT
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
cache=${ERIFACE_VM_CACHE:-$HOME/.cache/eriface-vm}
out=$(realpath "$1")
K=$(cat "$cache/kernel-version")
mon="$out/monitor.sock"; log="$out/serial.log"
rm -f "$mon" "$log" "$out"/*.ppm "$out"/*.png
start=$(date +%s)
# -no-reboot is not given: the scenario reboots the guest and the same qemu boots it again;
# snapshot=on keeps the image clean between runs while the guest's writes last the run.
qemu-system-x86_64 -m 2048 -smp 2 -accel tcg -nographic \
  -kernel "$cache/kernel-$K/root/boot/vmlinuz-$K" -initrd "$cache/initrd-$K.img" \
  -append "console=ttyS0 panic=-1 loglevel=4 root=/dev/vda ${ERIFACE_VM_APPEND:-}" \
  -drive "file=$cache/rootfs.ext4,format=raw,if=virtio,snapshot=on" \
  -virtfs "local,path=$out/share,mount_tag=vmtest,security_model=none,id=vmtest" \
  -vga std -monitor "unix:$mon,server,nowait" -serial "file:$log" -display none </dev/null >/dev/null 2>&1 &
qemu=$!
trap 'kill $qemu 2>/dev/null || true' EXIT
monitor() { python3 - "$mon" "$1" <<'PY'
import socket, sys, time
s = socket.socket(socket.AF_UNIX); s.connect(sys.argv[1]); s.recv(4096)
s.sendall((sys.argv[2] + "\n").encode()); time.sleep(1); s.close()
PY
}
deadline=$((start + ${ERIFACE_VM_TIMEOUT:-900}))
seen=""
while kill -0 $qemu 2>/dev/null; do
  if [ "$(date +%s)" -ge $deadline ]; then echo "vm: timed out after ${ERIFACE_VM_TIMEOUT:-900} s"; break; fi
  sleep 1
  [ -f "$log" ] || continue
  for name in $(sed -n 's/^VMTEST: screen \([a-z0-9_-]*\).*/\1/p' "$log" | tr -d '\r'); do
    case " $seen " in *" $name "*) continue ;; esac
    monitor "screendump $out/screen-$name.ppm"
    seen="$seen $name"
    echo "vm: screendump $name at $(( $(date +%s) - start )) s"
  done
done
end=$(date +%s)
kill $qemu 2>/dev/null || true
for p in "$out"/screen-*.ppm; do [ -f "$p" ] && python3 "$here/ppm2png.py" "$p" "${p%.ppm}.png"; done
echo "vm: ran $((end - start)) s; serial log $log"
