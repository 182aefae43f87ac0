#!/bin/sh
# mmdebstrap customize hook: the kernel's modules (with gpio-sim), the VM's devices, the
# service's test config, and a unit that reports to the serial console.
#   rootfs-overlay.sh ROOT K KERNEL_TREE GPIO_SIM_DIR
set -eu
root=$1; K=$2; kroot=$3; sim=$4
files=$(dirname "$0")/files
mkdir -p "$root/lib/modules"
cp -a "$kroot/lib/modules/$K" "$root/lib/modules/"
mkdir -p "$root/lib/modules/$K/extra"
cp "$sim/gpio-sim.ko" "$root/lib/modules/$K/extra/"
depmod -b "$root" "$K"
install -m 0644 "$files/eriface-vm.toml" "$root/etc/eriface/eriface.toml"
install -m 0755 "$files/kiosk-devices.sh" "$root/usr/local/sbin/kiosk-devices"
install -m 0644 "$files/kiosk-devices.service" "$root/etc/systemd/system/kiosk-devices.service"
install -m 0755 "$files/vm-report.sh" "$root/usr/local/sbin/vm-report"
install -m 0644 "$files/vm-report.service" "$root/etc/systemd/system/vm-report.service"
mkdir -p "$root/etc/systemd/system/multi-user.target.wants" "$root/etc/systemd/system/eriface.service.d"
ln -sf ../kiosk-devices.service "$root/etc/systemd/system/multi-user.target.wants/kiosk-devices.service"
ln -sf ../vm-report.service "$root/etc/systemd/system/multi-user.target.wants/vm-report.service"
# The service starts after the VM's devices exist.
printf '[Unit]\nAfter=kiosk-devices.service\nWants=kiosk-devices.service\n' > "$root/etc/systemd/system/eriface.service.d/vm.conf"
echo kiosk > "$root/etc/hostname"
# The journal on the serial console too, so the host can follow it.
mkdir -p "$root/etc/systemd/journald.conf.d"
printf '[Journal]\nForwardToConsole=yes\nMaxLevelConsole=info\nTTYPath=/dev/ttyS0\n' > "$root/etc/systemd/journald.conf.d/console.conf"
