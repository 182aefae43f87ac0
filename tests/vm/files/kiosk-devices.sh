#!/bin/sh
# The kiosk's devices in the VM: vivid (a V4L2 camera whose HDMI input loops back its
# output), gpio-sim (a GPIO chip whose line 3 is the button, pulled down = released); the
# display is bochs-drm (-vga std). The host's test folder is mounted at /mnt/vmtest.
set -eu
modprobe vivid n_devs=1 node_types=0x101
modprobe configfs
mountpoint -q /sys/kernel/config || mount -t configfs none /sys/kernel/config
modprobe gpio-sim
d=/sys/kernel/config/gpio-sim/kiosk
mkdir -p $d/bank0/line3
echo 8 > $d/bank0/num_lines
echo 1 > $d/live
udevadm settle
mkdir -p /mnt/vmtest
if modprobe 9pnet_virtio && modprobe 9p && mount -t 9p -o trans=virtio,version=9p2000.L,msize=262144 vmtest /mnt/vmtest; then
  /mnt/vmtest/bin/eriface-vm-feeder setup /dev/video0 /dev/video1
fi
ls -l /dev/video* /dev/dri/* /dev/gpiochip* > /dev/ttyS0 2>&1 || true
