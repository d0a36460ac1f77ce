#!/usr/bin/python3
"""Sod profiles against the exact solution: density, velocity, pressure and u against x (PNG).

Usage: plot_sod.py SNAPSHOT.h5 [-o out.png] [--riemann build/sph_riemann]
The exact solution comes from the project's Riemann solver (sph_riemann), at the snapshot time,
for the interface at x = 1 of the periodic slab.
"""
import argparse
import os
import subprocess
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


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("snapshot")
    p.add_argument("-o", "--output")
    here = os.path.dirname(os.path.abspath(__file__))
    p.add_argument("--riemann", default=os.path.join(here, "..", "build", "sph_riemann"))
    args = p.parse_args()
    s = sphio.load(args.snapshot)
    gamma = float(s.parameters.get("eos_gamma", 5.0 / 3.0))
    out = args.output or os.path.splitext(args.snapshot)[0] + "_profiles.png"
    x = s.x[:, 0]
    P = s.P
    cols = [("density", s.rho, 1), ("velocity", s.v[:, 0], 2), ("pressure", P, 3), ("internal energy", s.u, 4)]
    exact = None
    if os.path.exists(args.riemann):
        txt = subprocess.run([args.riemann, "--gamma", repr(gamma), "--t", repr(s.time), "--x0", "1",
                              "--xmin", "0", "--xmax", "2", "--n", "2000"],
                             check=True, capture_output=True, text=True).stdout
        exact = np.loadtxt(txt.splitlines())
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    for ax, (name, val, col) in zip(axes.flat, cols):
        ax.plot(x, val, ".", ms=1.5, color="tab:blue", alpha=0.4, label="sph particles")
        if exact is not None:
            ax.plot(exact[:, 0], exact[:, col], "-", color="k", lw=1.0, label="exact")
        ax.set_ylabel(name)
        ax.axvspan(0.5, 1.5, color="0.9", zorder=-1)
    axes[0, 0].legend(loc="upper right", fontsize=8)
    for ax in axes[1]:
        ax.set_xlabel("x")
    fig.suptitle("Sod %dD, t = %.3f, N = %d (L1 window shaded)" % (s.dim, s.time, s.n))
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print(out)


if __name__ == "__main__":
    main()
