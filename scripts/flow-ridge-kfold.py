#!/usr/bin/env python3
"""The linear terms' fit alone, on the real people's person-disjoint folds: a weighted ridge on
the flow features (the mouth's patch for the mouth's FAPs, the upper face's for the brows'
and lids'), as the trainer fits the linear terms (core/train/trainer.cpp), trained on the
synthetic people and the other folds' trainable real people and scored on the fold's people.
A quick way (a minute, not the half hour of scripts/realfaces-kfold.sh) to compare labels or
the ridge and the real people's share. The inputs are `eriface-tools eval --inputs-out`
dumps made with any model of the default geometry, e.g.

    eriface-tools eval --model models/default.erim --data build/data-v2/seed101 ... \\
        --inputs-out build/inputs/synthetic
    eriface-tools eval --model models/default.erim --data build/realfaces/FOLDER ... \\
        --inputs-out build/inputs/real
    scripts/flow-ridge-kfold.py build/inputs/synthetic build/inputs/real \\
        build/realfaces/index.tsv [--ridge 3] [--share 0.9] [--folds 4] [--mouth-eri]

--mouth-eri adds to the mouth's FAPs' fit the ERI's pixels over the mouth and chin, as the
trainer's linear terms read them (TrainConfig::linearMouth: the default canonical face's
columns 14-50 and rows 44-76, the ratio less 1).

The folds are realfaces-kfold.sh's (people sorted by name, dealt in turn). Needs NumPy
(Debian: python3-numpy); an offline experiment, not part of the build or the tests.
"""
import argparse
import sys

try:
    import numpy as np
except ImportError:
    sys.exit("flow-ridge-kfold.py: needs NumPy (apt-get install python3-numpy)")

UPPER = [19, 20, 31, 32, 33, 34, 35, 36]
MOUTH = [3, 4, 6, 7, 12, 13]
MOUTH_FLOW = 896  # the mouth patch's features come first (eriface model info)


def read(prefix):
    lines = open(prefix + ".tsv").read().splitlines()
    h = lines[0].split()  # "# faps 19,20,... eri 3024 flow 1336"
    faps = [int(v) for v in h[2].split(",")]
    eri, flow = int(h[4]), int(h[6])
    rows = [line.split("\t") for line in lines[2:]]
    x = np.fromfile(prefix + ".f32", dtype=np.float32).reshape(len(rows), -1)
    if x.shape[1] != len(faps) + eri + flow:
        sys.exit(f"{prefix}.f32: rows of {x.shape[1]} values, the .tsv says {len(faps) + eri + flow}")
    folders = [r[0].rstrip("/").split("/")[-1] for r in rows]
    eri_part = x[:, len(faps) : len(faps) + eri].astype(np.float64)
    return faps, x[:, : len(faps)].astype(np.float64), x[:, len(faps) + eri :].astype(np.float64), folders, eri_part


def mouth_pixels(eri):
    """The mask's pixels (the default 64 x 80 face's ellipse, row-major) in the mouth's box."""
    mask = [(y, x) for y in range(80) for x in range(64) if ((x + 0.5 - 32) / 26) ** 2 + ((y + 0.5 - 43) / 37) ** 2 <= 1]
    if len(mask) != eri:
        sys.exit(f"--mouth-eri: the dump's ERI has {eri} pixels, the default face's mask {len(mask)}")
    return np.array([i for i, (y, x) in enumerate(mask) if 44 <= y < 76 and 14 <= x < 50])


def pearson(a, b):
    a, b = a - a.mean(), b - b.mean()
    return float((a * b).sum() / np.sqrt((a * a).sum() * (b * b).sum()))


def ridge(x, y, w, lam):
    """Weighted ridge on standardised features: lam x the summed weight, as the trainer does."""
    mu = (w[:, None] * x).sum(0) / w.sum()
    sd = np.sqrt((w[:, None] * (x - mu) ** 2).sum(0) / w.sum()) + 1e-6
    z = (x - mu) / sd
    ym = (w[:, None] * y).sum(0) / w.sum()
    a = (z * w[:, None]).T @ z + lam * w.sum() * np.eye(z.shape[1])
    c = np.linalg.solve(a, (z * w[:, None]).T @ (y - ym))
    return lambda x2: ((x2 - mu) / sd) @ c + ym


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("synthetic")
    ap.add_argument("real")
    ap.add_argument("index")
    ap.add_argument("--ridge", type=float, default=3.0)
    ap.add_argument("--share", type=float, default=0.9, help="the real people's share of the fit's weight")
    ap.add_argument("--folds", type=int, default=4)
    ap.add_argument("--mouth-eri", action="store_true", help="the mouth's FAPs also read the ERI over the mouth")
    o = ap.parse_args()
    faps, ys, fs, _, es = read(o.synthetic)
    faps_r, yr, fr, folders, er = read(o.real)
    if o.mouth_eri:  # the mouth's pixels' ratio less 1 after the mouth's flow
        px = mouth_pixels(es.shape[1])
        fs = np.hstack([fs[:, :MOUTH_FLOW], np.clip(es[:, px], 0, 4) - 1, fs[:, MOUTH_FLOW:]])
        fr = np.hstack([fr[:, :MOUTH_FLOW], np.clip(er[:, px], 0, 4) - 1, fr[:, MOUTH_FLOW:]])
    mouth_end = MOUTH_FLOW + (len(mouth_pixels(es.shape[1])) if o.mouth_eri else 0)
    if faps_r != faps:
        sys.exit("the two dumps come from models with different FAPs")
    index = [line.split("\t") for line in open(o.index).read().splitlines()[1:]]
    person = {r[0]: r[1] for r in index}
    use = {r[0]: r[2] for r in index}
    people = sorted(set(person.values()))
    fold = np.array([people.index(person[f]) % o.folds for f in folders])
    trainable = np.array([use[f] == "train" for f in folders])
    result = {}
    for group, cols in ((UPPER, slice(mouth_end, None)), (MOUTH, slice(0, mouth_end))):
        k = [faps.index(f) for f in group]
        est = np.zeros((len(folders), len(k)))
        for f in range(o.folds):
            tr, te = (fold != f) & trainable, fold == f
            x = np.vstack([fs[:, cols], fr[tr][:, cols]])
            y = np.vstack([ys[:, k], yr[tr][:, k]])
            ns, nr = len(fs), int(tr.sum())
            w = np.concatenate([np.full(ns, (1 - o.share) / ns), np.full(nr, o.share / nr)])
            est[te] = ridge(x, y, w, o.ridge)(fr[te][:, cols])
        for j, fap in enumerate(group):
            labelled = ~np.isnan(yr[:, k[j]])
            result[fap] = pearson(est[labelled, j], yr[labelled, k[j]])
    for fap in MOUTH + UPPER:
        print(f"FAP {fap:2d}  r {result[fap]:.3f}")
    print(f"mean r {np.mean(list(result.values())):.3f} over {len(folders)} real frames, ridge {o.ridge}, share {o.share}"
          + (", the mouth's ERI too" if o.mouth_eri else ""))


if __name__ == "__main__":
    main()
