#!/usr/bin/env python3
"""The person-disjoint k-fold's tables from its per-frame dumps (scripts/realfaces-kfold.sh
writes them; this reruns on an existing output folder).

    scripts/kfold-table.py OUT [K]

Per FAP, pooled over the folds' held-out people: r and RMSE against the teacher for the model
trained on synthetic people only and for the one trained with the other folds' real people;
for the latter also the gain (the least-squares slope of the estimate on the label: 1 is the
right amount, below 1 the avatar moves too little), the direction (of the quarter of
frames with the largest |label|, the share whose estimate has the label's sign) and the
amount (on the same frames, how far the estimate goes along the label's sign over how far
the label goes: 1 is the teacher's amount on the clear movements). A second
table gives the mean r per kind of recording (the GRID clips, the ORL stills, the other
clips), as the stills and the clips fail differently, and a third the r per FAP and kind of
recording for the model with real people, beside the labels' sd there (a FAP the people of a
kind hardly move, as the GRID speakers their brows, has an r that says little), and a fourth
the mean r of the ORL stills by how far the head turned since the neutral still (meta.json's
head_turn_deg, the teacher's 3-D fit; read from the folders the dumps name, relative to the
working directory: run it from the project's root). A fifth says how noisy the teacher's
labels are on the clips: from each clip's runs of consecutive frames, the spread of the
second difference l[t] - (l[t-1] + l[t+1]) / 2, which for independent per-frame noise of sd s
is 1.5 s^2 (real motion adds to it, so s is at most that), and the r that an estimate of the
true movement without any error would still get against such labels, sqrt(1 - s^2 / sd^2)
(at least that). Writes OUT/table.md and OUT/pooled.json.
"""
import csv
import json
import math
import sys


def stats(xy):
    n = len(xy)
    mx = sum(x for x, _ in xy) / n
    my = sum(y for _, y in xy) / n
    sxx = sum((x - mx) ** 2 for x, _ in xy)
    syy = sum((y - my) ** 2 for _, y in xy)
    sxy = sum((x - mx) * (y - my) for x, y in xy)
    r = sxy / math.sqrt(sxx * syy) if sxx > 0 and syy > 0 else 0.0
    rmse = math.sqrt(sum((y - x) ** 2 for x, y in xy) / n)
    gain = sxy / sxx if sxx > 0 else 0.0
    big = sorted(xy, key=lambda p: -abs(p[0]))[: max(1, n // 4)]
    big = [p for p in big if p[0] != 0]
    direction = sum(1 for x, y in big if x * y > 0) / len(big) if big else 0.0
    # The amount on those frames: how far the estimate goes along the label's sign, over how
    # far the label goes (1: the avatar moves as far as the teacher says; unlike the gain, the
    # frames near neutral, whose noise the least-squares slope sees, do not count).
    size = sum(abs(x) for x, _ in big)
    amount = sum(y if x > 0 else -y for x, y in big) / size if size > 0 else 0.0
    return r, rmse, n, gain, direction, amount


def kind(folder):
    name = folder.rstrip("/").split("/")[-1]
    if name.startswith("grid_"):
        return "GRID clips"
    if name.startswith("orl_"):
        return "ORL stills"
    return "other clips"


def load(out, k, variant):
    rows = []
    for f in range(k):
        with open(f"{out}/fold{f}-{variant}.csv") as fh:
            for row in csv.DictReader(fh):
                rows.append((row["folder"], int(row["fap"]), float(row["label"]), float(row["estimate"]),
                             int(row["frame"])))
    return rows


def pooled(rows, keep=lambda folder: True):
    by = {}
    for folder, fap, label, est, _ in rows:
        if keep(folder):
            by.setdefault(fap, []).append((label, est))
    return {fap: stats(xy) for fap, xy in sorted(by.items())}


TURNS = [("within 5°", 0, 5), ("5–15°", 5, 15), ("over 15°", 15, 360)]


def turn_table(real_rows):
    """Mean r of the ORL stills by the head's turn since the neutral still; [] without meta.json."""
    turns = {}
    for folder in {f for f, *_ in real_rows if kind(f) == "ORL stills"}:
        try:
            with open(f"{folder}/meta.json") as fh:
                frames = json.load(fh)["frames"]
        except (OSError, KeyError, ValueError):
            return []
        turns[folder] = {fr["index"]: fr.get("head_turn_deg") for fr in frames}
    lines = ["| ORL stills, the head's turn since the neutral | frames | mean r with real people | mean gain |",
             "|---|---|---|---|"]
    for name, lo, hi in TURNS:
        rows = [(f, fap, lab, est, fr) for f, fap, lab, est, fr in real_rows
                if f in turns and turns[f].get(fr) is not None and lo <= turns[f][fr] < hi]
        if not rows:
            continue
        by = pooled(rows)
        frames = len({(f, fr) for f, _, _, _, fr in rows})
        lines.append(f"| {name} | {frames} | {sum(v[0] for v in by.values()) / len(by):.3f} | "
                     f"{sum(v[3] for v in by.values()) / len(by):.2f} |")
    return lines


def label_sd(rows, keep):
    by = {}
    for folder, fap, label, _, _ in rows:
        if keep(folder):
            by.setdefault(fap, []).append(label)
    sds = {}
    for fap, v in by.items():
        m = sum(v) / len(v)
        sds[fap] = math.sqrt(sum((x - m) ** 2 for x in v) / len(v))
    return sds


def noise_table(real_rows):
    """The teacher's per-frame noise on the clips (the stills have no neighbouring frames)."""
    series = {}
    for folder, fap, label, _, frame in real_rows:
        if kind(folder) != "ORL stills":
            series.setdefault((kind(folder), fap, folder), {})[frame] = label
    acc = {}  # (kind, fap) -> [sum of squared second differences, count, labels]
    for (name, fap, _), by_frame in series.items():
        a = acc.setdefault((name, fap), [0.0, 0, []])
        a[2].extend(by_frame.values())
        for t, v in by_frame.items():
            if t - 1 in by_frame and t + 1 in by_frame:
                a[0] += (v - 0.5 * (by_frame[t - 1] + by_frame[t + 1])) ** 2
                a[1] += 1
    names = sorted({n for n, _ in acc})
    lines = ["| FAP | " + " | ".join(f"{n}: labels' sd, noise sd, r ceiling" for n in names) + " |",
             "|---|" + "---|" * len(names)]
    for fap in sorted({f for _, f in acc}):
        cells = []
        for n in names:
            sq, count, labels = acc.get((n, fap), (0.0, 0, []))
            if count < 3:
                cells.append("")
                continue
            m = sum(labels) / len(labels)
            sd = math.sqrt(sum((x - m) ** 2 for x in labels) / len(labels))
            noise = math.sqrt(sq / count / 1.5)
            ceiling = math.sqrt(max(0.0, 1 - noise * noise / (sd * sd))) if sd > 0 else 0.0
            cells.append(f"{sd:.0f}, {noise:.1f}, {ceiling:.2f}")
        lines.append(f"| {fap} | " + " | ".join(cells) + " |")
    return lines


def wink_line(out, k):
    """The folds' composite winks (OUT/foldF-winks.csv, eriface-tools winks of the fold's own
    people): as eval's "winks", frames with one upper lid's label above 600 and the other's
    below 200; the share whose closed lid's estimate is above the open one's, and the
    estimates' mean difference over the labels'."""
    lids = {}
    for f in range(k):
        try:
            with open(f"{out}/fold{f}-winks.csv") as fh:
                for r in csv.DictReader(fh):
                    if r["fap"] in ("19", "20"):
                        lids.setdefault((r["folder"], r["frame"]), {})[r["fap"]] = (float(r["label"]), float(r["estimate"]))
        except FileNotFoundError:
            continue
    n = above = 0
    dl = de = 0.0
    for v in lids.values():
        if "19" not in v or "20" not in v:
            continue
        (l19, e19), (l20, e20) = v["19"], v["20"]
        side = 1 if l19 > 600 and l20 < 200 else -1 if l20 > 600 and l19 < 200 else 0
        if side == 0:
            continue
        n += 1
        above += side * (e19 - e20) > 0
        dl += side * (l19 - l20)
        de += side * (e19 - e20)
    if n == 0:
        return ""
    return (f"Composite real winks of the held-out people (eriface-tools winks): {n} frames, the closed lid's "
            f"estimate above the open one's in {100 * above / n:.0f} %, the estimates' difference "
            f"{de / dl:.2f} of the labels'.")


def main():
    out = sys.argv[1]
    k = int(sys.argv[2]) if len(sys.argv) > 2 else 4
    syn_rows, real_rows = load(out, k, "synthetic"), load(out, k, "real")
    a, b = pooled(syn_rows), pooled(real_rows)
    lines = [
        "| FAP | r synthetic only | r with real people | RMSE synthetic only | RMSE with real people | gain | direction | amount | frames |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for fap in sorted(b):
        lines.append(f"| {fap} | {a[fap][0]:.3f} | {b[fap][0]:.3f} | {a[fap][1]:.1f} | {b[fap][1]:.1f} | "
                     f"{b[fap][3]:.2f} | {b[fap][4]:.2f} | {b[fap][5]:.2f} | {b[fap][2]} |")
    mean = lambda d, i: sum(v[i] for v in d.values()) / len(d)
    lines.append(f"| mean | {mean(a, 0):.3f} | {mean(b, 0):.3f} | | | {mean(b, 3):.2f} | {mean(b, 4):.2f} | "
                 f"{mean(b, 5):.2f} | |")
    lines += ["", "| recordings | frames | mean r synthetic only | mean r with real people | mean gain |", "|---|---|---|---|---|"]
    kinds = {}
    for name in sorted({kind(f) for f, *_ in real_rows}):
        ka = pooled(syn_rows, lambda f: kind(f) == name)
        kb = pooled(real_rows, lambda f: kind(f) == name)
        frames = next(iter(kb.values()))[2]
        kinds[name] = {"frames": frames, "r_synthetic": mean(ka, 0), "r_real": mean(kb, 0), "gain": mean(kb, 3)}
        lines.append(f"| {name} | {frames} | {mean(ka, 0):.3f} | {mean(kb, 0):.3f} | {mean(kb, 3):.2f} |")
    names = sorted(kinds)
    lines += ["", "| FAP | " + " | ".join(f"r {n} (labels' sd)" for n in names) + " |",
              "|---|" + "---|" * len(names)]
    per_kind = {n: pooled(real_rows, lambda f, n=n: kind(f) == n) for n in names}
    sds = {n: label_sd(real_rows, lambda f, n=n: kind(f) == n) for n in names}
    for fap in sorted(b):
        cells = [f"{per_kind[n][fap][0]:.3f} ({sds[n][fap]:.0f})" if fap in per_kind[n] else "" for n in names]
        lines.append(f"| {fap} | " + " | ".join(cells) + " |")
    for n in names:
        kinds[n]["r_real_by_fap"] = {str(f): v[0] for f, v in per_kind[n].items()}
        kinds[n]["label_sd_by_fap"] = {str(f): v for f, v in sds[n].items()}
    turn_lines = turn_table(real_rows)
    if turn_lines:
        lines += [""] + turn_lines
    lines += [""] + noise_table(real_rows)
    wink = wink_line(out, k)
    if wink:
        lines += ["", wink]
    with open(f"{out}/table.md", "w") as fh:
        fh.write("\n".join(lines) + "\n")
    with open(f"{out}/pooled.json", "w") as fh:
        json.dump({"synthetic": {str(f): v[:3] for f, v in a.items()},
                   "real": {str(f): list(v) for f, v in b.items()},
                   "fields_real": ["r", "rmse", "frames", "gain", "direction", "amount"], "by_recording": kinds}, fh, indent=1)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
