#!/bin/bash
# The kiosk VM test's scenario. It runs inside the VM (vm-scenario.service, as root) from the
# host's folder /mnt/vmtest, and reports every step on the serial console ("VMTEST: step
# NAME ok|FAIL ...") and in /mnt/vmtest/results/steps.txt; tests/vm/check.py judges them.
# Boot 1: READY and "not calibrated" -> frames fed -> button -> calibration saved ->
# expressions (screendumps at neutral and at a smile) -> camera unplugged and back ->
# GPIO chip removed and back -> node-exporter scraped, the journal uploaded to journal-remote ->
# restart, with a glTF avatar ([avatar] file; screendump) ->
# watchdog restart -> the display's GPU removed from the PCI bus and back -> reboot.
# Boot 2: the calibration is still there.
set -u
S=/mnt/vmtest
R=$S/results
mkdir -p "$R" /var/lib/vmtest /run/vmtest
phase=$(cat /var/lib/vmtest/phase 2>/dev/null || echo 1)
PULL=/sys/devices/platform/gpio-sim.0/gpiochip0/sim_gpio3/pull
CAL=/var/lib/eriface/calibration.eric
UNCALIBRATED="press the button"   # the service's prompt while nobody is calibrated
feeder=

say() { echo "VMTEST: $*" > /dev/ttyS0; echo "$*" >> "$R/steps.txt"; }
value() { say "value $1 $2"; }
ok() { say "step $1 ok ${*:2}"; }
fail() {
  say "step $1 FAIL ${*:2}"
  systemctl status eriface --no-pager -n 30 > "$R/status-at-failure.txt" 2>&1
  journalctl -b -k -o short-monotonic --no-pager > "$R/kernel-boot$phase.log" 2>/dev/null
  finish
}
finish() {
  finished=1
  journalctl -b -o json --no-pager > "$R/journal-boot$phase.json" 2>/dev/null
  journalctl -b -u eriface -o short-monotonic --no-pager > "$R/eriface-boot$phase.log" 2>/dev/null
  say "done boot $phase"
  sync
  systemctl poweroff
  exit 0
}
# Whatever stops the script early still reports and powers the VM off (the host would
# otherwise wait for its time-out).
finished=0
trap '[ $finished = 1 ] || { say "step script FAIL the scenario stopped early (exit status $?)"; finish; }' EXIT
prop() { systemctl show -p "$1" --value eriface; }
cursor() { journalctl -u eriface -n 0 --show-cursor --no-pager | sed -n 's/^-- cursor: //p'; }
since() { journalctl -u eriface --after-cursor="$1" -o cat --no-pager; }
# wait_for SECONDS COMMAND...: true once COMMAND is, false after SECONDS.
wait_for() {
  local end=$((SECONDS + $1)); shift
  until "$@"; do
    [ $SECONDS -ge $end ] && return 1
    sleep 1
  done
}
logged() { since "$1" | grep -q -- "$2"; }
field() { journalctl -u eriface --after-cursor="$1" -o export --no-pager | grep -q "^$2\$"; }
active() { [ "$(prop ActiveState)" = active ]; }
# The STATUS= line follows the journal's line within a supervisor tick (50 ms), not with it.
status_starts() { case $(prop StatusText) in "$1"*) return 0 ;; esac; return 1; }

start_feeder() {
  rm -f /run/vmtest/cmd
  mkfifo /run/vmtest/cmd
  "$S/bin/eriface-vm-feeder" play /dev/video0 /dev/video1 "$S/synth/video.avi" /run/vmtest/cmd "$R/feed.log" \
    2>> "$R/feeder.err" &
  feeder=$!
  exec 3> /run/vmtest/cmd
}
show() { echo "show $1 $2" >&3; }

systemctl is-system-running --wait > /dev/null 2>&1
value "boot${phase}_s" "$(awk "BEGIN{printf \"%.1f\", $(systemctl show -p ActiveEnterTimestampMonotonic --value multi-user.target) / 1e6}")"

if [ "$phase" = 2 ]; then
  # ---- after the reboot ----------------------------------------------------------------
  wait_for 120 active || fail reboot "eriface is $(prop ActiveState) after the reboot"
  journalctl -b -u eriface -o cat --no-pager | grep -q "calibration loaded from $CAL" ||
    fail reboot "the service did not load $CAL at start after the reboot"
  [ "$(sha256sum < $CAL)" = "$(cat /var/lib/vmtest/calibration.sha)" ] ||
    fail reboot "$CAL changed across the reboot"
  st=$(prop StatusText)
  case $st in *"$UNCALIBRATED"*) fail reboot "status after the reboot: '$st'" ;; esac
  ok reboot "calibration loaded at boot, file unchanged, status '$st'"
  finish
fi

# ---- boot 1 again: the guest rebooted by itself in the middle of boot 1 ----------------------
# (a kernel panic: panic=-1 reboots at once). The first boot's steps are in steps.txt; this
# boot's logs go beside them, and the kernel's lines from the boot that ended are kept.
if [ -e /var/lib/vmtest/boot1-started ]; then
  phase=1-again
  journalctl -b -1 -k -o short-monotonic --no-pager > "$R/kernel-boot1.log" 2>/dev/null
  say "step script FAIL the guest rebooted by itself during boot 1 (a kernel panic or a reset; see serial.log and results/kernel-boot1.log)"
  finish
fi
touch /var/lib/vmtest/boot1-started
sync

# ---- boot 1: the service is up and says it is not calibrated ------------------------------
wait_for 120 active || fail ready "eriface is $(prop ActiveState)/$(prop SubState), not active (READY=1 never came)"
start_us=$(prop ExecMainStartTimestampMonotonic)
ready_us=$(prop ActiveEnterTimestampMonotonic)
value ready_s "$(awk "BEGIN{printf \"%.1f\", ($ready_us - $start_us) / 1e6}")"
value ready_since_boot_s "$(awk "BEGIN{printf \"%.1f\", $ready_us / 1e6}")"
journalctl -b -u eriface -o cat --no-pager | grep -q "^Started eriface.service" || fail ready "no 'Started eriface.service' in the journal"
ok ready "$(journalctl -b -u eriface -o cat --no-pager | grep -m1 '^source ')"

c0=$(journalctl -b -u eriface -o export --no-pager | sed -n 's/^__CURSOR=//p' | head -1)
st=$(prop StatusText)
case $st in *"$UNCALIBRATED"*) ;; *) fail not_calibrated "status '$st' does not ask for a calibration" ;; esac
wait_for 60 field "$c0" "ERIFACE_CALIBRATED=0" || fail not_calibrated "no journal line with ERIFACE_CALIBRATED=0"
field "$c0" "ERIFACE_FACE=tracking" && fail not_calibrated "a face was reported before any was shown"
ok not_calibrated "status '$st'; journal ERIFACE_CALIBRATED=0, no face"

# ---- a synthetic person in front of the camera ----------------------------------------------
c=$(cursor)
start_feeder
show 0 neutral
wait_for 120 field "$c" "ERIFACE_FACE=tracking" || fail face "the service never reported ERIFACE_FACE=tracking on the fed frames ($(tail -1 "$R/feeder.err" 2>/dev/null))"
ok face "ERIFACE_FACE=tracking"

# ---- the button ------------------------------------------------------------------------------
c=$(cursor)
if [ ! -e "$S/break-button" ]; then
  echo pull-up > $PULL
  sleep 0.3
  echo pull-down > $PULL
fi
wait_for 20 logged "$c" "calibration requested (button)" || fail button "no 'calibration requested (button)' after the press"
wait_for 120 logged "$c" "calibration accepted" || fail button "no 'calibration accepted': $(since "$c" | grep -m1 'calibration rejected')"
perm=$(stat -c '%U:%G %a' $CAL 2>/dev/null)
[ "$perm" = "eriface:eriface 640" ] || fail button "$CAL is '$perm', expected eriface:eriface 640"
ok button "$(since "$c" | grep -m1 'calibration accepted'); $CAL $perm"
value calibration "$(since "$c" | grep -m1 -o 'calibration accepted ([0-9]* neutral frames)')"

sleep 6
say "screen neutral"
sleep 8

# ---- expressions -------------------------------------------------------------------------------
c_expr=$(cursor)
while read -r n hold label; do
  show "$n" "$label"
  sleep "$hold"
done < "$S/schedule.txt"
smile=$(cat "$S/smile.txt")
show "$smile" smile
sleep 6
say "screen smile"
sleep 8
field "$c_expr" "ERIFACE_CALIBRATED=1" || fail expressions "no journal line with ERIFACE_CALIBRATED=1 during the expressions"
field "$c_expr" "ERIFACE_FACE=tracking" || fail expressions "no journal line with ERIFACE_FACE=tracking during the expressions"
ok expressions "$(wc -l < "$S/schedule.txt") frames shown"
show 0 neutral

# ---- the camera goes away and comes back ----------------------------------------------------------
pid=$(prop MainPID)
restarts=$(prop NRestarts)
c=$(cursor)
echo vivid.0 > /sys/bus/platform/drivers/vivid/unbind || fail camera "cannot unbind vivid"
wait_for 30 logged "$c" "camera lost" || fail camera "no 'camera lost' in the journal after vivid was unbound"
wait_for 5 status_starts "no camera" || fail camera "status while unplugged: '$(prop StatusText)'"
sleep 5
exec 3>&-   # the feeder reads its end of file and lets go of the dead device
wait "$feeder" 2>/dev/null
echo vivid.0 > /sys/bus/platform/drivers/vivid/bind || fail camera "cannot bind vivid again"
udevadm settle
"$S/bin/eriface-vm-feeder" setup /dev/video0 /dev/video1 2>> "$R/feeder.err" || fail camera "vivid set-up after the replug failed"
wait_for 60 logged "$c" "camera back" || fail camera "no 'camera back' in the journal after vivid came back"
start_feeder
show 0 neutral
[ "$(prop MainPID)" = "$pid" ] && [ "$(prop NRestarts)" = "$restarts" ] ||
  fail camera "the service restarted (pid $pid -> $(prop MainPID))"
ok camera "$(since "$c" | grep -m1 'camera lost') / $(since "$c" | grep -m1 'camera back'); same pid $pid"
sleep 5

# ---- the GPIO chip goes away and comes back ----------------------------------------------------------
# gpio-sim's chip removed while the service holds the line (what unplugging a USB GPIO
# adapter does), then made again: the service says so, keeps running, takes the button back
# by itself, and a press calibrates again.
pid=$(prop MainPID)
restarts=$(prop NRestarts)
c=$(cursor)
echo 0 > /sys/kernel/config/gpio-sim/kiosk/live || fail gpio "cannot take gpio-sim's chip away"
wait_for 20 logged "$c" "GPIO chip went away" || fail gpio "no 'GPIO chip went away' in the journal after the chip was removed"
sleep 3
echo 1 > /sys/kernel/config/gpio-sim/kiosk/live || fail gpio "cannot make gpio-sim's chip again"
udevadm settle
wait_for 30 logged "$c" "button back" || fail gpio "no 'button back' in the journal after the chip came back ($(since "$c" | grep -m1 'button not back yet'); $(ls /dev/gpiochip* 2>&1 | tr '\n' ' '))"
pull=$(ls /sys/devices/platform/gpio-sim.*/gpiochip*/sim_gpio3/pull 2>/dev/null | head -1)
[ -n "$pull" ] || fail gpio "gpio-sim's line 3 is not in sysfs after the chip came back"
c2=$(cursor)
echo pull-up > "$pull"
sleep 0.3
echo pull-down > "$pull"
wait_for 20 logged "$c2" "calibration requested (button)" || fail gpio "the button did nothing after the chip came back"
[ "$(prop MainPID)" = "$pid" ] && [ "$(prop NRestarts)" = "$restarts" ] ||
  fail gpio "the service restarted (pid $pid -> $(prop MainPID))"
ok gpio "$(since "$c" | grep -m1 'GPIO chip went away' | cut -c1-80)... / $(since "$c" | grep -m1 'button back'); a press after it calibrated; same pid $pid"
wait_for 60 logged "$c2" "calibration accepted" || true
sleep 3

# ---- the fleet's view: node-exporter's scrape, and the journal sent to a collector --------------
# node-exporter (Debian's package, its textfile collector on /var/lib/prometheus/node-exporter)
# serves the service's metrics on the VM's loopback; a plain HTTP GET through bash.
scrape() {
  exec 5<> /dev/tcp/127.0.0.1/9100 || return 1
  printf 'GET /metrics HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n' >&5
  cat <&5 > /run/vmtest/scrape.txt
  exec 5>&-
}
metric() { sed -n "s/^$1 //p" /run/vmtest/scrape.txt | head -1; }
scraped() { scrape && grep -q '^eriface_up 1' /run/vmtest/scrape.txt && [ "$(metric eriface_camera_losses_total)" = 1 ]; }
wait_for 60 scraped || fail metrics "node-exporter does not serve eriface_up 1 with the camera loss counted ($(grep -c '^eriface_' /run/vmtest/scrape.txt 2>/dev/null) eriface lines; $(systemctl is-active prometheus-node-exporter))"
cp /run/vmtest/scrape.txt "$R/scrape.txt"
# As the journal says: calibrated and tracking in its last line, one "camera lost" in this process.
# The file and the journal line are written at the same tick, every 10 s; a scrape just
# before a tick and the journal read just after it (the gpio step's press has just
# recalibrated) differ, so the two are taken again until they agree, for up to 30 s.
agree() {
  last=$(journalctl -u eriface -o export -n 200 --no-pager | grep -a '^ERIFACE_CALIBRATED=' | tail -1)
  [ "$last" = "ERIFACE_CALIBRATED=$(metric eriface_calibrated)" ] && return 0
  scrape
  return 1
}
wait_for 30 agree || fail metrics "eriface_calibrated $(metric eriface_calibrated), the journal's last line $last"
cp /run/vmtest/scrape.txt "$R/scrape.txt"
[ "$(metric eriface_camera_up)" = 1 ] || fail metrics "eriface_camera_up $(metric eriface_camera_up) after the camera came back"
shown=$(metric eriface_frames_shown_total)
[ "${shown:-0}" -gt 0 ] 2>/dev/null || fail metrics "eriface_frames_shown_total '$shown'"
grep -q '^eriface_info{.*model="/usr/share/eriface/default.erim"' /run/vmtest/scrape.txt ||
  fail metrics "no eriface_info with the model in use"
ok metrics "$(grep -c '^eriface_' /run/vmtest/scrape.txt) eriface lines scraped; calibrated $(metric eriface_calibrated), camera losses $(metric eriface_camera_losses_total), frames shown $shown, fps $(metric eriface_fps)"
# journal-upload sends this journal to a journal-remote listening on the loopback (plain
# HTTP here; the README's operator section has the TLS set-up).
mkdir -p /var/log/journal/remote
/lib/systemd/systemd-journal-remote --listen-http=127.0.0.1:19532 --split-mode=none \
  --output=/var/log/journal/remote/all.journal > "$R/journal-remote.log" 2>&1 &
remote=$!
sleep 2
/lib/systemd/systemd-journal-upload --url=http://127.0.0.1:19532 > "$R/journal-upload.log" 2>&1 &
upload=$!
received() { journalctl --file=/var/log/journal/remote/all.journal -o export --no-pager 2>/dev/null | grep -aq '^ERIFACE_FPS='; }
wait_for 120 received || fail journal_remote "journal-remote received no ERIFACE_FPS field ($(tail -1 "$R/journal-upload.log"))"
fields=$(journalctl --file=/var/log/journal/remote/all.journal -o export --no-pager | grep -ao '^ERIFACE_[A-Z0-9_]*=' | sort -u | tr -d = | tr '\n' ' ')
kill "$upload" "$remote" 2>/dev/null
ok journal_remote "received: $fields"

# ---- a clean restart: the FAPs it wrote, and the calibration loaded again ------------------------
# (ERIFACE_VM_BREAK=panic: the guest kernel crashes here, where its slab fault was seen.)
if [ -e "$S/break-panic" ]; then sync; echo c > /proc/sysrq-trigger; fi
# The installer also sets an avatar from a file ([avatar] file) before the start.
c=$(cursor)
systemctl stop eriface
cp /var/lib/eriface/vmtest-faps.csv "$R/faps.csv" 2>/dev/null || fail restart "the service wrote no /var/lib/eriface/vmtest-faps.csv"
AVATAR=/var/lib/eriface/avatar.glb
install -m 644 -o eriface -g eriface "$S/avatar.glb" "$AVATAR" || fail restart "cannot install $S/avatar.glb"
printf '\n[avatar]\nfile = "%s"\n' "$AVATAR" >> /etc/eriface/eriface.toml
systemctl start eriface || fail restart "systemctl start eriface failed: $(since "$c" | grep -m1 'avatar')"
logged "$c" "calibration loaded from $CAL" || fail restart "the restarted service did not load $CAL"
ok restart "$(wc -l < "$R/faps.csv") FAP rows written; calibration loaded again"

# ---- the avatar from the file on the screen --------------------------------------------------
logged "$c" "avatar $AVATAR (" || fail avatar "the start-up line does not name $AVATAR: $(since "$c" | grep -m1 'source ')"
show "$smile" smile
sleep 8
say "screen avatar"
sleep 8
show 0 neutral
ok avatar "$(since "$c" | grep -m1 -o "avatar $AVATAR ([^)]*)")"

# ---- a hung service: systemd's watchdog restarts it -------------------------------------------
sleep 10
pid=$(prop MainPID)
restarts=$(prop NRestarts)
c=$(cursor)
if [ ! -e "$S/break-stall" ]; then touch /run/eriface/stall; fi
t0=$SECONDS
restarted() { [ "$(prop NRestarts)" -gt "$restarts" ] && active && [ "$(prop MainPID)" != "$pid" ]; }
wait_for 150 restarted || fail watchdog "no watchdog restart within 150 s (NRestarts $(prop NRestarts))"
value watchdog_restart_s $((SECONDS - t0))
logged "$c" "Watchdog timeout" || fail watchdog "systemd did not log a watchdog timeout"
logged "$c" "calibration loaded from $CAL" || fail watchdog "the service restarted by the watchdog did not load $CAL"
st=$(prop StatusText)
case $st in *"$UNCALIBRATED"*) fail watchdog "status after the watchdog restart: '$st'" ;; esac
ok watchdog "$(since "$c" | grep -m1 'Watchdog timeout'); new pid $(prop MainPID), calibration loaded"

# ---- the display goes away and comes back ----------------------------------------------------------
# The virtual GPU (bochs-drm, QEMU's -vga std) removed from the PCI bus while the service
# holds it (what a display adapter's driver going away does: every ioctl on the open device
# fails with ENODEV), then found again by a rescan: the service says so, goes on feeding
# the watchdog, opens the new DRM device by itself and shows the avatar (the glTF one the
# avatar step set, read again) again, same process. Once, and the last step before the
# reboot: the guest kernel (Debian 12's 6.1) now and then corrupts its own slab (a general
# protection fault in kmem_cache_alloc at a service start), seen after three removals in a
# row and once after none; a removal should not add to it before the steps that restart.
pid=$(prop MainPID)
restarts=$(prop NRestarts)
c=$(cursor)
cr=$c
gpu=$(readlink -f /sys/class/drm/card0/device)
[ -e "$gpu/remove" ] || fail display "no PCI device behind /sys/class/drm/card0 ($gpu)"
echo 1 > "$gpu/remove" || fail display "cannot remove $gpu"
wait_for 30 logged "$cr" "display lost" ||
  fail display "no 'display lost' in the journal after $gpu was removed ($(since "$cr" | grep -m1 'fatal signal') $(since "$cr" | grep -m1 'in mapping'))"
wait_for 5 status_starts "no display" || fail display "status while the display was away: '$(prop StatusText)'"
sleep 4
[ "$(prop MainPID)" = "$pid" ] || fail display "the service restarted while the display was away (pid $pid -> $(prop MainPID))"
echo 1 > /sys/bus/pci/rescan || fail display "cannot rescan the PCI bus"
udevadm settle
wait_for 60 logged "$cr" "display back" ||
  fail display "no 'display back' in the journal after the rescan ($(ls /dev/dri 2>&1 | tr '\n' ' '))"
sleep 2
say "screen display"
sleep 2
[ "$(prop MainPID)" = "$pid" ] && [ "$(prop NRestarts)" = "$restarts" ] ||
  fail display "the service restarted (pid $pid -> $(prop MainPID))"
ok display "$(since "$c" | grep -m1 'display lost') / $(since "$c" | grep -m1 'display back'); same pid $pid"

# ---- reboot ------------------------------------------------------------------------------------
sha256sum < $CAL > /var/lib/vmtest/calibration.sha
echo 2 > /var/lib/vmtest/phase
echo quit >&3
exec 3>&-
wait "$feeder" 2>/dev/null
journalctl -b -o json --no-pager > "$R/journal-boot1.json"
journalctl -b -u eriface -o short-monotonic --no-pager > "$R/eriface-boot1.log"
say "rebooting"
finished=1
sync
systemctl reboot
