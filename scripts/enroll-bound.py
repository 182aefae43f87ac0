#!/usr/bin/python3
"""How much can a linear personal model gain? (issue 21, two bounds)

For each imitating synthetic person (a folder made by `eriface-tools synth --imitate`), per
FAP a ridge regression on every feature the engine sees (the whitened eigen-ERI and flow
features) and the generic model's estimate, scored by r on the second half of the person's
free performance against the generic estimate:
  truth:  fitted to the person's true FAPs on the first half of the free performance (what a
          personal model could do with 30 s of varied, perfectly labelled frames);
  enroll: fitted to the frames the enrollment took, labelled with what the avatar showed
          (the device's data, with every feature instead of the device's ten).

    scripts/enroll-bound.sh                      # makes the inputs, then calls this
    scripts/enroll-bound.py ENROLL.csv FEATURES.csv DUMP.csv META.json ...

ENROLL.csv is `eriface-tools eval --enroll --enroll-dump` over all the people; then per person
FEATURES.csv (`eval --features-out`), DUMP.csv (`eval --dump`), both on the person's folder,
and the folder's meta.json. Needs python3-numpy (Debian's).
"""
import os
import csv
import json
import sys

import numpy as np

LAMBDAS = [1, 10, 100, 1000, 10000]


def enrollment_frames(enroll_csv, folder):
    """The frames the enrollment took and the FAPs the avatar showed for each."""
    out = []
    with open(enroll_csv) as f:
        rows = csv.reader(f)
        hdr = next(rows)
        faps = {int(h[3:]): k for k, h in enumerate(hdr) if h.startswith('fap')}
        for r in rows:
            if r[0] == folder and r[1] == 'enroll':
                out.append((int(r[2]), {fap: float(r[k]) for fap, k in faps.items()}))
    return out


def ridge_r(xa, ya, xb, yb, lam):
    """r on (xb, yb) of a ridge fitted on (xa, ya); the first and last columns unpenalised."""
    p = lam * np.eye(xa.shape[1])
    p[0, 0] = p[-1, -1] = 0
    w = np.linalg.solve(xa.T @ xa + p, xa.T @ ya)
    return np.corrcoef(xb @ w, yb)[0, 1]


def person(enroll_csv, features_csv, dump_csv, meta_json):
    feat = {}
    with open(features_csv) as f:
        for r in csv.reader(f):
            if r[0] != 'folder':
                feat[int(r[1])] = np.array([float(v) for v in r[2:]])
    lab, est = {}, {}
    with open(dump_csv) as f:
        for r in csv.reader(f):
            if r[0] == 'folder':
                continue
            i, fap = int(r[1]), int(r[2])
            lab.setdefault(fap, {})[i] = float(r[3])
            est.setdefault(fap, {})[i] = float(r[4])
    with open(meta_json) as f:
        e = json.load(f)['enrollment']
    start = e['start_frame'] + e['frames']
    frames = sorted(i for i in feat if i >= start)
    taken = [(i, shown) for i, shown in enrollment_frames(enroll_csv, os.path.dirname(meta_json)) if i in feat]
    xall = np.array([feat[i] for i in frames])
    mu, sd = xall.mean(0), xall.std(0) + 1e-6
    x = (xall - mu) / sd
    xe = (np.array([feat[i] for i, _ in taken]) - mu) / sd
    n = len(frames)
    h = n // 2
    generic, bound, enrolled = {}, {}, {}
    for fap in sorted(lab):
        if 48 <= fap <= 50:  # head pose: not an expression FAP
            continue
        y = np.array([lab[fap][i] for i in frames])
        g = np.array([est[fap][i] for i in frames])
        if y[:h].std() < 1e-6 or y[h:].std() < 1e-6:
            continue
        a = np.concatenate([np.ones((n, 1)), x, g[:, None]], 1)
        generic[fap] = np.corrcoef(g[h:], y[h:])[0, 1]
        bound[fap] = [ridge_r(a[:h], y[:h], a[h:], y[h:], lam) for lam in LAMBDAS]
        ye = np.array([shown.get(fap, 0.0) for _, shown in taken])
        if ye.std() < 10:  # the enrollment did not move it: the generic estimate stays
            enrolled[fap] = [generic[fap]] * len(LAMBDAS)
            continue
        ge = np.array([est[fap][i] for i, _ in taken])
        ae = np.concatenate([np.ones((len(taken), 1)), xe, ge[:, None]], 1)
        enrolled[fap] = [ridge_r(ae, ye, a[h:], y[h:], lam) for lam in LAMBDAS]
    return generic, bound, enrolled


def main(argv):
    if len(argv) < 4 or (len(argv) - 1) % 3:
        sys.exit(__doc__)
    rows = []
    print('mean r on the 2nd half of the free performance; the ridges by lambda %s' % LAMBDAS)
    for k in range(1, len(argv), 3):
        g, b, e = person(argv[0], *argv[k:k + 3])
        rows.append((g, b, e))
        print('%s: generic %.3f; truth %s; enroll %s' %
              (os.path.dirname(argv[k + 2]), np.mean(list(g.values())),
               ' '.join('%.3f' % v for v in np.mean(list(b.values()), 0)),
               ' '.join('%.3f' % v for v in np.mean(list(e.values()), 0))))
    mg = np.mean([np.mean(list(g.values())) for g, _, _ in rows])
    for name, col in (('truth', 1), ('enroll', 2)):
        m = np.mean([np.mean(list(r[col].values()), 0) for r in rows], 0)
        best = int(np.argmax(m))
        print('mean over %d people: generic %.3f; %s, best lambda (%g) %.3f: %+.3f' %
              (len(rows), mg, name, LAMBDAS[best], m[best], m[best] - mg))


if __name__ == '__main__':
    main(sys.argv[1:])
