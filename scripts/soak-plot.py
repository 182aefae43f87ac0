#!/usr/bin/python3
# Draws a soak's samples (scripts/soak.sh OUT: OUT/rss.tsv) as OUT/soak.png: resident
# memory, open descriptors and threads, the frame rate of each 10 s, the latency p50 / p99
# since the start and the drops, against the run's time. Needs Debian's python3-matplotlib
# (this is Debian's python3, not a virtual environment's).
#   scripts/soak-plot.py [OUT]        (default build/soak)
import sys

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit("soak-plot: needs matplotlib (apt-get install python3-matplotlib)")

out = sys.argv[1] if len(sys.argv) > 1 else "build/soak"
rows = [l.split("\t") for l in open(f"{out}/rss.tsv").read().split("\n")[1:] if l]
if not rows:
    sys.exit(f"soak-plot: {out}/rss.tsv has no samples")


def col(i, cast=float):
    return [(int(r[0]) / 60, cast(r[i])) for r in rows if len(r) > i and r[i] not in ("", "-")]


fig, ax = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
t, v = zip(*col(1))
ax[0].plot(t, [x / 1024 for x in v])
ax[0].set_ylabel("resident memory (MiB)")
for i, name in ((2, "open descriptors"), (3, "threads")):
    pts = col(i, int)
    if pts:
        t, v = zip(*pts)
        ax[1].plot(t, v, label=name)
ax[1].set_ylabel("count")
ax[1].legend()
pts = col(4)
if pts:
    t, v = zip(*pts)
    ax[2].plot(t, v)
ax[2].set_ylabel("frames shown a second")
ax[2].set_ylim(0, 30)
for i, name in ((5, "latency p50 (ms)"), (6, "latency p99 (ms)")):
    pts = col(i)
    if pts:
        t, v = zip(*pts)
        ax[3].plot(t, v, label=name)
pts = col(7)
if pts:
    t, v = zip(*pts)
    ax[3].plot(t, v, label="drops so far")
ax[3].set_ylabel("ms / frames")
ax[3].set_xlabel("minutes since the launch (the first 1-2: the synthetic camera renders its frames)")
ax[3].legend()
fig.suptitle(f"eriface soak: {out}")
fig.tight_layout()
fig.savefig(f"{out}/soak.png", dpi=80)
print(f"soak-plot: wrote {out}/soak.png")
