#!/usr/bin/python3
"""Draw the Keplerian ring (scene ring) at chosen orbits: one panel per orbit, particles coloured
by surface density, plus the ring diagnostics from timeseries.csv when present.

Usage: plot_ring.py OUTPUT_DIR [--orbits 0 5 10] [--out ring.png] [--rings]
The snapshot nearest to each requested orbit (T = 2 pi) is used; write snapshots every orbit with
-output_interval 6.283185307179586. --rings also prints, for each chosen snapshot, the rms of
|r - r0| of the particles of each initial ring (inner to outer; r0 from the first snapshot, which
must be the initial state): where the ring starts to come apart.
"""
import argparse
import csv
import glob
import math
import os
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

try:
    import sphio
except ImportError:  # run from a checkout where the package is not installed: the checkout's python/
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
    import sphio


def ring_table(first, chosen):
    """Prints the rms |r - r0| of each initial ring (the particles sharing an initial radius)."""
    if first.time != 0:
        sys.exit("plot_ring.py --rings: the first snapshot is at t = %g, not the initial state" % first.time)
    o = np.argsort(first.ids)
    ids0 = first.ids[o]
    r0 = np.hypot(first.x[o, 0], first.x[o, 1])
    radii, ring = np.unique(np.round(r0, 9), return_inverse=True)
    print("rings at r0 = " + " ".join("%.3f" % r for r in radii))
    for s in chosen:
        q = np.argsort(s.ids)
        if not np.array_equal(s.ids[q], ids0):
            sys.exit("plot_ring.py --rings: %s holds other particles than the first snapshot" % s.path)
        d2 = (np.hypot(s.x[q, 0], s.x[q, 1]) - r0) ** 2
        rms = np.sqrt(np.bincount(ring, weights=d2) / np.bincount(ring))
        print("%5.1f orbits  rms |r - r0|: %s" % (s.time / (2 * math.pi), " ".join("%.3f" % v for v in rms)))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run")
    p.add_argument("--orbits", type=float, nargs="+", default=None)
    p.add_argument("--out", default=None)
    p.add_argument("--rings", action="store_true", help="print the rms displacement of each initial ring")
    a = p.parse_args()
    snaps = [sphio.load(f) for f in sorted(glob.glob(os.path.join(a.run, "snapshot_*.h5")))]
    if not snaps:
        sys.exit("plot_ring.py: no snapshot_*.h5 in %s" % a.run)
    times = np.array([s.time for s in snaps]) / (2 * math.pi)
    wanted = a.orbits if a.orbits else list(times[:: max(1, len(times) // 4)])[:4]
    chosen = [snaps[int(np.argmin(np.abs(times - w)))] for w in wanted]
    if a.rings:
        ring_table(snaps[0], chosen)
    series = os.path.join(a.run, "timeseries.csv")
    rows = list(csv.DictReader(open(series))) if os.path.exists(series) else []
    ncol = len(chosen) + (1 if rows else 0)
    fig, axes = plt.subplots(1, ncol, figsize=(4.2 * ncol, 4.4), squeeze=False)
    vmax = max(float(np.percentile(s.rho, 99)) for s in chosen)
    for ax, s in zip(axes[0], chosen):
        sc = ax.scatter(s.x[:, 0], s.x[:, 1], c=s.rho, s=0.6, cmap="viridis", vmin=0, vmax=vmax, linewidths=0)
        ax.set_aspect("equal")
        ax.set_xlim(-1.6, 1.6)
        ax.set_ylim(-1.6, 1.6)
        ax.set_title("%.1f orbits" % (s.time / (2 * math.pi)))
    # The colour bar in an inset beside the last panel, so that every panel keeps the same size.
    cax = axes[0, len(chosen) - 1].inset_axes([1.03, 0.1, 0.04, 0.8])
    fig.colorbar(sc, cax=cax, label="surface density")
    if rows:
        ax = axes[0, -1]
        t = [float(r["orbits"]) for r in rows]
        for key in ("rms_vphi_deviation", "displaced_fraction"):
            if key in rows[0]:
                ax.plot(t, [float(r[key]) for r in rows], label=key)
        ax.axhline(0.1, color="k", lw=0.6, ls=":")
        ax.set_xlabel("orbits")
        ax.legend(fontsize=7, loc="upper left")
        if "alpha_mean" in rows[0]:  # on its own axis: a floor of alpha = 4 would flatten the criteria
            ax2 = ax.twinx()
            ax2.plot(t, [float(r["alpha_mean"]) for r in rows], color="tab:green", lw=0.8)
            ax2.set_ylabel("mean alpha", color="tab:green")
            ax2.set_ylim(bottom=0)
        ax.set_title("break criterion: 0.1")
    out = a.out or os.path.join(a.run, "ring.png")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(out)


main()
