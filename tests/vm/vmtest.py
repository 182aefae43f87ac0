#!/usr/bin/env python3
"""The kiosk VM test's host side (standard library only).

  vmtest.py prepare SYNTH_DIR SHARE   the frames the scenario shows, and when
  vmtest.py check OUT                 judges OUT/share/results and the screendumps,
                                      prints the summary; exit 1 naming the failed step
"""
import json
import os
import re
import statistics
import sys

from ppm2png import read_ppm, write_png

# What the scenario must report, in order (tests/vm/scenario.sh), with what each proves.
STEPS = [
    ("ready", "eriface.service reached READY at boot"),
    ("not_calibrated", "the service said it was not calibrated and saw no face"),
    ("face", "the fed frames reached the service (a face tracked)"),
    ("button", "the button press calibrated the neutral face, the file saved eriface:eriface 640"),
    ("expressions", "the expressions were shown; the journal reported them"),
    ("camera", "the camera was unplugged and came back without a restart"),
    ("gpio", "the GPIO chip went away and came back; the button worked again, without a restart"),
    ("metrics", "node-exporter served the service's metrics, consistent with the journal"),
    ("journal_remote", "journal-upload sent the journal to journal-remote, ERIFACE_* fields received"),
    ("restart", "a restarted service loaded the calibration"),
    ("avatar", "with [avatar] file set, the restarted service drove the glTF avatar on the screen"),
    ("watchdog", "a hung service was restarted by systemd's watchdog, calibration kept"),
    ("display", "the display's GPU was removed from the bus and found again; the avatar back on it, without a restart"),
    ("reboot", "after a reboot the calibration was loaded at boot"),
]
HOLD_S = 2.0          # each expression frame is held this long
SETTLE_S = 0.8        # and judged from this long after it was put out (the filter settles)
SCORED = {3: "jaw (open_jaw)", 12: "left lip corner (raise_l_cornerlip)", 13: "right lip corner (raise_r_cornerlip)"}


def read_fap(path):
    """labels.fap (MPEG-4 FAP text): {frame: {fap: value}}."""
    with open(path) as f:
        lines = [l.split() for l in f if l.strip() and not l.startswith("#")]
    frames = {}
    i = 1  # lines[0]: version, name, fps, frames
    while i + 1 < len(lines):
        mask = [int(x) for x in lines[i]]
        vals = lines[i + 1]
        values, k = {}, 1
        for fap in (n + 1 for n, m in enumerate(mask[:68]) if m):
            if fap <= 2:  # the viseme (4 tokens) and the expression (6): not scored here
                k += 4 if fap == 1 else 6
                continue
            values[fap] = float(vals[k])
            k += 1
        frames[int(vals[0])] = values
        i += 2
    return frames


def prepare(synth, share):
    truth = read_fap(os.path.join(synth, "labels.fap"))
    n = len(truth)
    # 30 frames spread over the sequence after its neutral opening (the first second).
    picks = [24 + round(k * (n - 25) / 29) for k in range(30)]
    with open(os.path.join(share, "schedule.txt"), "w") as f:
        for p in picks:
            f.write(f"{p} {HOLD_S} expr\n")
    smile = max(range(24, n), key=lambda k: truth[k].get(12, 0) + truth[k].get(13, 0))
    with open(os.path.join(share, "smile.txt"), "w") as f:
        f.write(f"{smile}\n")
    print(f"vmtest: {len(picks)} expression frames held {HOLD_S} s each; the smile is frame {smile} "
          f"(lip corners {truth[smile].get(12, 0):.0f}, {truth[smile].get(13, 0):.0f})")


def region_diff(a, b, w, x0, y0, x1, y1):
    """Mean absolute difference (0-255) over a rectangle of two RGB images."""
    total, count = 0, 0
    for y in range(y0, y1, 2):
        row = (y * w) * 3
        for x in range(x0, x1, 2):
            i = row + x * 3
            total += abs(a[i] - b[i]) + abs(a[i + 1] - b[i + 1]) + abs(a[i + 2] - b[i + 2])
            count += 3
    return total / max(count, 1)


KERNEL_FAULT = re.compile(r"general protection fault|\bBUG\b|\bOops\b|Kernel panic|kernel BUG at|"
                          r"Unable to handle kernel|Object corrupt|Redzone overwritten|Poison overwritten")


def kernel_faults(serial):
    """The serial console's lines that report the guest kernel's faults (not the service's own
    lines forwarded from the journal)."""
    try:
        with open(serial, errors="replace") as f:
            lines = [l.strip() for l in f]
    except FileNotFoundError:
        return []
    return [l for l in lines if KERNEL_FAULT.search(l) and "eriface[" not in l and "VMTEST" not in l]


def check(out):
    share = os.path.join(out, "share")
    res = os.path.join(share, "results")
    problems, summary = [], []
    steps, values = {}, {}
    try:
        with open(os.path.join(res, "steps.txt")) as f:
            for line in f:
                w = line.split(maxsplit=3)
                if len(w) >= 3 and w[0] == "step":
                    steps[w[1]] = (w[2], w[3].strip() if len(w) > 3 else "")
                elif len(w) >= 3 and w[0] == "value":
                    values[w[1]] = line.split(maxsplit=2)[2].strip()
    except FileNotFoundError:
        problems.append("the guest wrote no results (see serial.log: did the VM boot, was /mnt/vmtest mounted?)")
    last = None
    for name, what in STEPS:
        st = steps.get(name)
        if st is None:
            if not problems or last is not None:
                problems.append(f"step '{name}' did not happen ({what})" +
                                (f"; the last step that did was '{last}'" if last else ""))
            break
        if st[0] != "ok":
            problems.append(f"step '{name}' failed: {st[1]}")
            break
        last = name

    if "script" in steps:
        problems.insert(0, steps["script"][1])

    def v(key, unit=""):
        return values[key] + unit if key in values else "-"
    summary.append(f"boot to multi-user: {v('boot1_s', ' s')} (after the reboot {v('boot2_s', ' s')}); "
                   f"eriface READY {v('ready_s', ' s')} after its start ({v('ready_since_boot_s', ' s')} after boot)")
    summary.append(f"calibration: {v('calibration')}")

    # The journal's structured lines while a calibrated face was there.
    fps, p50, p99, faces = [], [], [], {}
    jpath = os.path.join(res, "journal-boot1.json")
    if os.path.exists(jpath):
        with open(jpath) as f:
            for line in f:
                try:
                    e = json.loads(line)
                except ValueError:
                    continue
                if "ERIFACE_FPS" not in e:
                    continue
                faces[e.get("ERIFACE_FACE")] = faces.get(e.get("ERIFACE_FACE"), 0) + 1
                if e.get("ERIFACE_CALIBRATED") == "1" and e.get("ERIFACE_FACE") == "tracking":
                    fps.append(float(e["ERIFACE_FPS"]))
                    p50.append(float(e["ERIFACE_LATENCY_P50_MS"]))
                    p99.append(float(e["ERIFACE_LATENCY_P99_MS"]))
        summary.append(f"journal (journalctl -o json): {sum(faces.values())} ERIFACE_* lines, faces {faces}; calibrated "
                       f"and tracking: {len(fps)} lines, fps median {statistics.median(fps) if fps else 0:.1f}, latency "
                       f"p50 median {statistics.median(p50) if p50 else 0:.0f} ms, p99 max {max(p99) if p99 else 0:.0f} ms")
        if not fps and last in ("expressions", "camera", "gpio", "metrics", "journal_remote", "restart", "avatar", "watchdog", "display", "reboot"):
            problems.append("the journal has no ERIFACE_* line with ERIFACE_CALIBRATED=1 and ERIFACE_FACE=tracking")
    # The FAPs the service estimated against what it was shown.
    fpath, lpath = os.path.join(res, "faps.csv"), os.path.join(res, "feed.log")
    if os.path.exists(fpath) and os.path.exists(lpath):
        truth = read_fap(os.path.join(share, "synth", "labels.fap"))
        with open(fpath) as f:
            header = f.readline().strip().split(",")
            rows = [[float(x) for x in l.split(",")] for l in f if l.strip()]
        col = {int(h[3:]): i for i, h in enumerate(header) if h.startswith("fap")}
        with open(lpath) as f:
            fed = [(int(a), int(b), c) for a, b, c in (l.split() for l in f if l.strip())]
        shown = [(t, n) for t, n, label in fed if label == "expr"]
        ends = [t for t, _, _ in fed]
        summary.append(f"frames: {len(fed)} put out by the feeder, {len(rows)} displayed by the service (its FAP rows)")
        for fap, name in SCORED.items():
            xs, ys = [], []
            for t, n in shown:
                nxt = min((e for e in ends if e > t), default=t + int(HOLD_S * 1e9))
                got = [r[col[fap]] for r in rows if t + SETTLE_S * 1e9 <= r[0] < nxt] if fap in col else []
                if got:
                    xs.append(truth[n].get(fap, 0.0))
                    ys.append(statistics.median(got))
            r = statistics.correlation(xs, ys) if len(xs) > 2 and len(set(xs)) > 1 and len(set(ys)) > 1 else float("nan")
            values[f"r{fap}"] = r
            summary.append(f"FAP {fap} {name}: Pearson r {r:.2f} over {len(xs)} held frames")
        if last in ("restart", "avatar", "watchdog", "display", "reboot") and not values["r3"] >= 0.5:
            problems.append(f"the estimated jaw opening does not follow the shown faces (r {values['r3']:.2f} < 0.5)")
    # The screen at neutral and at the smile.
    neutral, smile = os.path.join(out, "screen-neutral.ppm"), os.path.join(out, "screen-smile.ppm")
    if os.path.exists(neutral) and os.path.exists(smile):
        w, h, a = read_ppm(neutral)
        w2, h2, b = read_ppm(smile)
        # The avatar's head fills the middle of the screen; its mouth is the lower middle
        # (render/avatar_view: the head centred, the mouth at about 62-78 % of the height).
        mouth = region_diff(a, b, w, int(w * 0.38), int(h * 0.60), int(w * 0.62), int(h * 0.80))
        corner = region_diff(a, b, w, 0, 0, int(w * 0.15), int(h * 0.15))
        centre = [a[((h // 2) * w + x) * 3] for x in range(0, w, 8)]
        on_screen = max(centre) - min(centre) > 40
        if (w, h) == (w2, h2):  # side by side, for a person to look at
            write_png(os.path.join(out, "screens.png"), 2 * w, h,
                      b"".join(a[y * w * 3:(y + 1) * w * 3] + b[y * w * 3:(y + 1) * w * 3] for y in range(h)))
        summary.append(f"screendumps: screen-neutral.png, screen-smile.png, screens.png ({w}x{h}); mouth region changed by "
                       f"{mouth:.1f}/255 on average, a screen corner by {corner:.1f}; avatar on screen: {on_screen}")
        if (w, h) != (w2, h2) or not on_screen or mouth < 3.0 or mouth < 3 * corner:
            problems.append("the screendumps do not show the avatar's mouth changing between neutral and smile")
    elif last in ("expressions", "camera", "gpio", "metrics", "journal_remote", "restart", "avatar", "watchdog", "display", "reboot"):
        problems.append("the host took no screendump at neutral and at the smile")
    # The screen after the display's GPU came back: the avatar on it again.
    back = os.path.join(out, "screen-display.ppm")
    if os.path.exists(back):
        w4, h4, d = read_ppm(back)
        centre = [d[((h4 // 2) * w4 + x) * 3] for x in range(0, w4, 8)]
        summary.append(f"screendump after the display came back: screen-display.png ({w4}x{h4}); avatar on screen: "
                       f"{max(centre) - min(centre) > 40}")
        if not max(centre) - min(centre) > 40:
            problems.append("the screendump after the display came back does not show the avatar")
    elif last in ("display", "reboot"):
        problems.append("the host took no screendump after the display came back")
    # The glTF avatar at the same smile: on the screen, and not the built-in head.
    avatar = os.path.join(out, "screen-avatar.ppm")
    if os.path.exists(avatar) and os.path.exists(smile):
        w, h, a = read_ppm(smile)
        w3, h3, c = read_ppm(avatar)
        centre = [c[((h3 // 2) * w3 + x) * 3] for x in range(0, w3, 8)]
        on_screen = max(centre) - min(centre) > 40
        face = region_diff(a, c, w, int(w * 0.35), int(h * 0.25), int(w * 0.65), int(h * 0.80)) if (w, h) == (w3, h3) else 0
        if (w, h) == (w3, h3):
            write_png(os.path.join(out, "screens-avatar.png"), 2 * w, h,
                      b"".join(a[y * w * 3:(y + 1) * w * 3] + c[y * w * 3:(y + 1) * w * 3] for y in range(h)))
        summary.append(f"screendump of the glTF avatar: screen-avatar.png, screens-avatar.png beside the built-in head; "
                       f"the face region differs from the built-in head's by {face:.1f}/255; avatar on screen: {on_screen}")
        if not on_screen or face < 10:
            problems.append("the screendump with [avatar] file set does not show another avatar on the screen")
    elif last in ("avatar", "watchdog", "display", "reboot"):
        problems.append("the host took no screendump of the glTF avatar")
    summary.append(f"faults: camera unplugged and back without a restart: {'yes' if steps.get('camera', ('',))[0] == 'ok' else 'no'}; "
                   f"display's GPU removed and back without a restart: {'yes' if steps.get('display', ('',))[0] == 'ok' else 'no'}; "
                   f"watchdog restart after a stall: {'yes, ' + v('watchdog_restart_s', ' s') if steps.get('watchdog', ('',))[0] == 'ok' else 'no'}; "
                   f"calibration kept across the reboot: {'yes' if steps.get('reboot', ('',))[0] == 'ok' else 'no'}")
    # The guest kernel's own faults on the serial console (Debian 12's 6.1 under emulation has
    # corrupted its slab now and then): named in the summary and kept in OUT/kernel-fault.txt,
    # which vm-test.sh reads to boot a fresh guest once more.
    faults = kernel_faults(os.path.join(out, "serial.log"))
    if "rebooted by itself" in steps.get("script", ("", ""))[1]:  # a panic reboots at once (panic=-1)
        faults.append("the guest rebooted by itself during boot 1")
    fault_file = os.path.join(out, "kernel-fault.txt")
    if faults:
        summary.append(f"guest kernel fault on the serial console ({len(faults)} lines): {faults[0]}")
        with open(fault_file, "w") as f:
            f.write("\n".join(faults) + "\n")
    elif os.path.exists(fault_file):
        os.remove(fault_file)
    print("vm summary:")
    for name, what in STEPS:
        st = steps.get(name)
        print(f"  [{'ok' if st and st[0] == 'ok' else 'FAIL' if st else '--'}] {name}: {st[1] if st else what}")
    for s in summary:
        print("  " + s)
    if problems:
        for p in problems:
            print("vm test FAILED: " + p)
        return 1
    print("vm test passed")
    return 0


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "prepare":
        prepare(sys.argv[2], sys.argv[3])
    elif len(sys.argv) == 3 and sys.argv[1] == "check":
        sys.exit(check(sys.argv[2]))
    else:
        sys.exit(__doc__)
