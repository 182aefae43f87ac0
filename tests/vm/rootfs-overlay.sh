#!/bin/sh
# mmdebstrap customize hook: the kernel's modules (with gpio-sim), the VM's devices, the
# service's config edited for the VM, and the unit that runs the scenario from the host's folder.
#   rootfs-overlay.sh ROOT K KERNEL_TREE GPIO_SIM_DIR
set -eu
root=$1; K=$2; kroot=$3; sim=$4
files=$(dirname "$0")/files
mkdir -p "$root/lib/modules"
cp -a "$kroot/lib/modules/$K" "$root/lib/modules/"
mkdir -p "$root/lib/modules/$K/extra"
cp "$sim/gpio-sim.ko" "$root/lib/modules/$K/extra/"
depmod -b "$root" "$K"
# The package's own kiosk config (/etc/eriface/eriface.toml, already v4l2:/dev/video0 and
# kms), edited as an installer would for this VM: vivid's "HDMI 0" input (the loopback of
# its output) with a quarter of its 1280x720; gpio-sim's line 3, active high (pull-up =
# pressed), its chip named by its label (a chip that goes and comes back keeps its label,
# not its number: the scenario's gpio step makes it gpiochip1); and for a CPU emulated in software a 640x480 mode and 12 calibration frames
# over up to 30 s. The one test-only switch: the stall file the watchdog step creates
# (/run/eriface is emptied at every start, so the restarted service runs normally).
"$(dirname "$0")/edit-config.py" "$root/etc/eriface/eriface.toml" \
  'source.input=3' 'source.width=320' 'source.height=180' 'display.mode="640x480"' \
  'gpio.chip="gpio-sim.0-node0"' 'gpio.line=3' 'gpio.active_low=false' 'gpio.bias="as-is"' \
  'calibration.frames=12' 'calibration.timeout_s=30.0' 'stats.journal_interval_s=5.0' \
  'testing.stall_file="/run/eriface/stall"' \
  'stats.prometheus_file="/var/lib/prometheus/node-exporter/eriface.prom"'
# The metrics for node-exporter's textfile collector, as the README's "Monitoring a fleet"
# sets them up: its folder writable by the service's group, and the unit allowed to write there.
printf 'd /var/lib/prometheus/node-exporter 0775 prometheus eriface -\n' > "$root/etc/tmpfiles.d/eriface-metrics.conf"
install -m 0755 "$files/kiosk-devices.sh" "$root/usr/local/sbin/kiosk-devices"
install -m 0644 "$files/kiosk-devices.service" "$root/etc/systemd/system/kiosk-devices.service"
install -m 0644 "$files/vm-scenario.service" "$root/etc/systemd/system/vm-scenario.service"
mkdir -p "$root/etc/systemd/system/multi-user.target.wants" "$root/etc/systemd/system/eriface.service.d"
ln -sf ../kiosk-devices.service "$root/etc/systemd/system/multi-user.target.wants/kiosk-devices.service"
ln -sf ../vm-scenario.service "$root/etc/systemd/system/multi-user.target.wants/vm-scenario.service"
# The packaged unit, after the VM's devices exist, also writing the FAPs it shows (with
# their capture times) so the test can compare them with the synthetic truth.
cat > "$root/etc/systemd/system/eriface.service.d/vm.conf" <<'UNIT'
[Unit]
After=kiosk-devices.service
Wants=kiosk-devices.service

[Service]
ExecStart=
ExecStart=/usr/bin/eriface run --config /etc/eriface/eriface.toml --fap-out /var/lib/eriface/vmtest-faps.csv
ReadWritePaths=/var/lib/prometheus/node-exporter
UNIT
echo kiosk > "$root/etc/hostname"
# A persistent journal (the scenario reads the boot before a reboot), also on the serial
# console so that the host's log shows what happened.
mkdir -p "$root/var/log/journal" "$root/etc/systemd/journald.conf.d"
printf '[Journal]\nStorage=persistent\nForwardToConsole=yes\nMaxLevelConsole=info\nTTYPath=/dev/ttyS0\n' > "$root/etc/systemd/journald.conf.d/console.conf"
