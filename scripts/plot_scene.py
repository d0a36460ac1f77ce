#!/usr/bin/python3
"""Pictures of a run: a kernel-interpolated map (2-D plane, or the mid-plane slice in 3-D) of the
last snapshot, the scene's time series, and radial profiles against the exact solution where one
exists (sod, gresho, sedov, noh). PNGs are written next to the outputs.

Usage: plot_scene.py OUTPUT_DIR [--field Density] [--snapshot N] [--npix 400]
"""
import argparse
import csv
import os
import subprocess
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
try:
    import sphio
except ImportError:  # run from a checkout where the package is not installed: the checkout's python/
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
    import sphio


def plot_map(snap, field, npix, out):
    img, ext = sphio.interpolate_map(snap, field, npix)
    fig, ax = plt.subplots(figsize=(6.5, 6.5 * (ext[3] - ext[2]) / (ext[1] - ext[0]) + 0.6))
    im = ax.imshow(img, origin="lower", extent=ext, cmap="viridis", interpolation="nearest")
    fig.colorbar(im, ax=ax, shrink=0.8, label=field)
    where = "" if snap.dim == 2 else " (mid-plane slice)"
    ax.set_title("%s%s, t = %.3f, N = %d" % (snap.scene, where, snap.time, snap.n))
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def plot_series(path, out):
    """Conservation (relative energy change, momentum and angular-momentum change) and every
    scene column of timeseries.csv against time."""
    with open(path) as f:
        rows = list(csv.DictReader(f))
    if len(rows) < 2:
        return None
    cols = rows[0].keys()
    t = np.array([float(r["time"]) for r in rows])
    col = lambda k: np.array([float(r[k]) for r in rows])  # noqa: E731
    panels = [("energy_rel_drift", col("energy_rel_drift"))]
    mom = [k for k in cols if k.startswith("momentum_")]
    if mom:
        p = np.stack([col(k) for k in mom], axis=1)
        panels.append(("|p - p0|", np.linalg.norm(p - p[0], axis=1)))
    ang = [k for k in cols if k.startswith("angular_momentum")]
    if ang:
        L = np.stack([col(k) for k in ang], axis=1)
        L0 = max(np.linalg.norm(L[0]), 1e-300)
        panels.append(("|L - L0| / |L0|", np.linalg.norm(L - L[0], axis=1) / L0))
    skip = {"time", "step", "kinetic", "thermal", "potential", "energy", "energy_rel_drift"}
    panels += [(k, col(k)) for k in cols if k not in skip and k not in mom and k not in ang]
    fig, axes = plt.subplots(len(panels), 1, figsize=(7, 2.0 * len(panels)), sharex=True, squeeze=False)
    for ax, (k, y) in zip(axes[:, 0], panels):
        ax.plot(t, y, "-")
        ax.set_ylabel(k, fontsize=8)
    axes[-1, 0].set_xlabel("time")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def plot_profile(snap, out, riemann):
    x, v, rho = snap.x, snap.v, snap.rho
    fig, ax = plt.subplots(figsize=(7, 4.5))
    if snap.scene == "gresho":
        X, Y = x[:, 0] - 0.5, x[:, 1] - 0.5
        r = np.hypot(X, Y)
        vphi = (-Y * v[:, 0] + X * v[:, 1]) / np.maximum(r, 1e-30)
        rr = np.linspace(0, 0.5, 400)
        exact = np.where(rr < 0.2, 5 * rr, np.where(rr < 0.4, 2 - 5 * rr, 0))
        ax.plot(r, vphi, ".", ms=1, alpha=0.3, label="particles")
        ax.plot(rr, exact, "k-", label="exact")
        ax.set_xlabel("r"), ax.set_ylabel("v_phi"), ax.set_xlim(0, 0.5)
    elif snap.scene in ("sedov", "noh"):
        c = np.zeros(snap.dim) if snap.scene == "noh" else np.full(snap.dim, 0.5)
        r = np.sqrt(((x - c) ** 2).sum(axis=1))
        ax.plot(r, rho, ".", ms=1, alpha=0.3, label="particles")
        t = snap.time
        if snap.scene == "sedov" and snap.dim == 3:
            ax.axvline(1.15167 * (t * t) ** 0.2, color="k", ls="--", label="exact shock radius")
        if snap.scene == "noh":
            g = float(snap.parameters.get("eos_gamma", 5 / 3))
            rr = np.linspace(1e-3, 0.8, 400)
            ex = np.where(rr < t / 3, ((g + 1) / (g - 1)) ** snap.dim, (1 + t / rr) ** (snap.dim - 1))
            ax.plot(rr, ex, "k-", label="exact")
            ax.set_xlim(0, 0.8)
        else:
            ax.set_xlim(0, 0.5)
        ax.set_xlabel("r"), ax.set_ylabel("density")
    else:
        plt.close(fig)
        return None
    ax.legend()
    ax.set_title("%s, t = %.3f" % (snap.scene, snap.time))
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("output_dir")
    p.add_argument("--field", default="Density")
    p.add_argument("--snapshot", type=int, default=-1)
    p.add_argument("--npix", type=int, default=400)
    p.add_argument("--riemann", default=os.path.join(HERE, "..", "build", "sph_riemann"))
    a = p.parse_args()
    snaps = sphio.snapshots(a.output_dir)
    if not snaps:
        raise SystemExit("plot_scene: no snapshots in " + a.output_dir)
    snap = sphio.load(snaps[a.snapshot])
    made = []
    if snap.scene == "sod":
        made.append(subprocess.run([sys.executable, os.path.join(HERE, "plot_sod.py"), snap.path, "-o",
                                    os.path.join(a.output_dir, "profiles.png"), "--riemann", a.riemann],
                                   check=True, capture_output=True, text=True).stdout.strip())
    if snap.dim >= 2:
        made.append(plot_map(snap, a.field, a.npix, os.path.join(a.output_dir, "map_%s.png" % a.field.lower())))
    ts = os.path.join(a.output_dir, "timeseries.csv")
    if os.path.exists(ts):
        made.append(plot_series(ts, os.path.join(a.output_dir, "timeseries.png")))
    if snap.scene in ("gresho", "sedov", "noh"):
        made.append(plot_profile(snap, os.path.join(a.output_dir, "profile.png"), a.riemann))
    for m in made:
        if m:
            print(m)


if __name__ == "__main__":
    main()
