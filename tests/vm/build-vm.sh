#!/usr/bin/env bash
# Builds the kiosk VM's parts from Debian packages, cached in ${ERIFACE_VM_CACHE:-~/.cache/eriface-vm}:
#   kernel/   Debian's kernel image and modules (dpkg -x), and its headers
#   gpio-sim.ko, built out of tree (Debian's kernel has neither GPIO_SIM nor IRQ_SIM)
#   rootfs.ext4  a Debian 12 root (mmdebstrap) with systemd, Mesa and the project's .deb
#   initrd.img   a busybox first stage that mounts the root and switches to systemd
#
#   tests/vm/build-vm.sh build/eriface_0.1.0_amd64.deb
#
# Needs root only for nothing (mmdebstrap runs as root here; mke2fs -d needs no mount).
set -euo pipefail
deb=$(realpath "$1")
here=$(cd "$(dirname "$0")" && pwd)
cd "$here/../.."
cache=${ERIFACE_VM_CACHE:-$HOME/.cache/eriface-vm}
mkdir -p "$cache"
cache=$(realpath "$cache")

need=(qemu-system-x86 busybox-static build-essential bc flex bison libelf-dev libssl-dev cpio kmod e2fsprogs mmdebstrap)
"$here/../../scripts/install-missing.sh" build-vm "${need[@]}" >/dev/null

# ---- kernel: the newest 6.1 ABI that has headers ---------------------------------------
K=$(apt-cache search --names-only '^linux-headers-6\.1\.0-[0-9]+-amd64$' | cut -d' ' -f1 | sed 's/linux-headers-//' | sort -V | tail -1)
abi=${K%-amd64}
kdir="$cache/kernel-$K"
if [ ! -f "$kdir/done" ]; then
  echo "build-vm: kernel $K"
  rm -rf "$kdir"; mkdir -p "$kdir/debs"
  (cd "$kdir/debs" && apt-get download -q "linux-image-$K" "linux-headers-$K" "linux-headers-$abi-common" linux-kbuild-6.1 linux-source-6.1 >/dev/null)
  for d in "$kdir"/debs/*.deb; do dpkg -x "$d" "$kdir/root"; done
  depmod -b "$kdir/root" "$K"
  # The headers' Makefile includes the -common one by its absolute path under /usr/src.
  sed -i "s|/usr/src/linux-headers-$abi-common|$kdir/root/usr/src/linux-headers-$abi-common|g" \
    "$kdir/root/usr/src/linux-headers-$K/Makefile"
  touch "$kdir/done"
fi
kroot="$kdir/root"

# ---- gpio-sim, out of tree ----------------------------------------------------------------
sim="$cache/gpio-sim-$K"
if [ ! -f "$sim/gpio-sim.ko" ]; then
  echo "build-vm: gpio-sim for $K"
  rm -rf "$sim"; mkdir -p "$sim"
  tar -xJf "$kroot"/usr/src/linux-source-6.1.tar.xz -C "$sim" --strip-components=1 \
    linux-source-6.1/drivers/gpio/gpio-sim.c linux-source-6.1/drivers/gpio/gpiolib.h linux-source-6.1/kernel/irq/irq_sim.c
  mv "$sim/drivers/gpio/gpio-sim.c" "$sim/gpio-sim-main.c"
  mv "$sim/drivers/gpio/gpiolib.h" "$sim/gpiolib.h"
  mv "$sim/kernel/irq/irq_sim.c" "$sim/irq_sim.c"
  sed -i 's|#include "gpiolib.h"|#include "gpiolib.h"|' "$sim/gpio-sim-main.c"
  # Modules may not call handle_simple_irq(irq_to_desc()): dispatch through the domain.
  sed -i 's|handle_simple_irq(irq_to_desc(irqnum));|generic_handle_domain_irq(work_ctx->domain, offset);|' "$sim/irq_sim.c"
  grep -q generic_handle_domain_irq "$sim/irq_sim.c" || { echo "build-vm: irq_sim.c changed upstream; patch it" >&2; exit 1; }
  printf 'obj-m := gpio-sim.o\ngpio-sim-y := gpio-sim-main.o irq_sim.o\n' > "$sim/Kbuild"
  make -s -C "$kroot/usr/src/linux-headers-$K" M="$sim" modules >/dev/null
fi

# ---- root file system -----------------------------------------------------------------------
# Keyed by what the package holds (its control files, with the md5sums of every file), not
# by its bytes: rebuilding the same package changes only its time stamps.
# With the fleet's tools an operator installs beside the package: node-exporter (its
# textfile collector reads the service's metrics) and journal-remote / journal-upload.
include="systemd-sysv,udev,kmod,dbus,v4l-utils,gpiod,libdrm-tests,ca-certificates,prometheus-node-exporter,systemd-journal-remote"
key=$( (echo "$include"; dpkg-deb --ctrl-tarfile "$deb" | tar -xO; cat "$here/rootfs-overlay.sh" "$here/edit-config.py" "$here"/files/*) | sha256sum | cut -c1-12)
rootfs="$cache/rootfs-$key.ext4"
if [ ! -f "$rootfs" ]; then
  echo "build-vm: root file system (mmdebstrap, about a minute)"
  tree=$(mktemp -d /tmp/eriface-vmroot.XXXXXX)
  cp "$deb" "$tree.deb"
  mmdebstrap --quiet --variant=minbase --hook-dir=/usr/share/mmdebstrap/hooks/file-mirror-automount \
    --include="$include,$tree.deb" \
    --customize-hook="$here/rootfs-overlay.sh \"\$1\" $K $kroot $sim" \
    bookworm "$tree" http://deb.debian.org/debian
  rm -f "$tree.deb"
  rm -f "$cache"/rootfs-*.ext4
  mke2fs -q -t ext4 -d "$tree" "$rootfs" 3G >/dev/null
  rm -rf "$tree"
fi
ln -sf "$(basename "$rootfs")" "$cache/rootfs.ext4"

# ---- first-stage initramfs ------------------------------------------------------------------
initrd="$cache/initrd-$K.img"
if [ ! -f "$initrd" ]; then
  ird=$(mktemp -d /tmp/eriface-initrd.XXXXXX)
  mkdir -p "$ird"/{bin,dev,proc,sys,newroot,lib/modules}
  cp /bin/busybox "$ird/bin/busybox"
  for m in crc32c_generic virtio_pci virtio_blk ext4; do
    for f in $(modprobe -d "$kroot" -S "$K" --show-depends "$m" | awk '$1=="insmod"{print $2}'); do
      cp -n "$f" "$ird/lib/modules/" 2>/dev/null || true
      echo "$(basename "$f")" >> "$ird/lib/modules/order"
    done
  done
  cat > "$ird/init" <<'INIT'
#!/bin/busybox sh
/bin/busybox mount -t proc proc /proc
/bin/busybox mount -t sysfs sys /sys
/bin/busybox mount -t devtmpfs dev /dev
for m in $(/bin/busybox cat /lib/modules/order); do
  f=/lib/modules/$m
  case $f in *.xz) /bin/busybox xz -dc $f > /tmp.ko && f=/tmp.ko ;; esac
  /bin/busybox insmod $f 2>/dev/null
done
/bin/busybox mount -t ext4 /dev/vda /newroot || { echo "initrd: cannot mount /dev/vda"; exec /bin/busybox sh; }
/bin/busybox umount /proc /sys
exec /bin/busybox switch_root /newroot /sbin/init
INIT
  chmod +x "$ird/init"
  (cd "$ird" && find . | cpio -o -H newc --quiet | gzip -1) > "$initrd"
  rm -rf "$ird"
fi
echo "build-vm: kernel $kroot/boot/vmlinuz-$K, initrd $initrd, root $rootfs"
echo "$K" > "$cache/kernel-version"
