#!/usr/bin/python3
"""Writes the 3-D Sod shock tube initial condition as a SWIFT example's makeIC.py would: a
GADGET/SWIFT-layout HDF5 file with /Header (BoxSize, Dimension, NumPart_*) and /PartType0
(Coordinates, Velocities, Masses, InternalEnergy, SmoothingLength, ParticleIDs).

Usage: make_ic_sod.py OUT.h5 [--resolution 64] [--gamma 1.6666667] [--eta 1.2348]
Same lattices as the built-in sod scene: box [0,2]x[0,0.5]^2, left rho = 1, P = 1 at spacing 1/R,
right rho = 0.125, P = 0.1 at spacing 2/R, equal masses.
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "python"))
from sphio.ic import write_ic  # noqa: E402


def lattice(n, lo, d):
    i, j, k = np.meshgrid(np.arange(n[0]), np.arange(n[1]), np.arange(n[2]), indexing="ij")
    # x fastest, as the built-in scene emits them
    pts = np.stack([lo[0] + (i + 0.5) * d[0], lo[1] + (j + 0.5) * d[1], lo[2] + (k + 0.5) * d[2]], axis=-1)
    return pts.transpose(2, 1, 0, 3).reshape(-1, 3)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("out")
    p.add_argument("--resolution", type=int, default=64)
    p.add_argument("--gamma", type=float, default=5.0 / 3.0)
    p.add_argument("--eta", type=float, default=1.2348)
    a = p.parse_args()
    R, g = a.resolution, a.gamma
    left = lattice((R, R // 2, R // 2), (0.0, 0.0, 0.0), (1.0 / R, 0.5 / (R // 2), 0.5 / (R // 2)))
    right = lattice((R // 2, R // 4, R // 4), (1.0, 0.0, 0.0), (1.0 / (R // 2), 0.5 / (R // 4), 0.5 / (R // 4)))
    x = np.concatenate([left, right])
    n = x.shape[0]
    m = np.full(n, 1.0 * 0.25 / left.shape[0])
    u = np.concatenate([np.full(left.shape[0], 1.0 / ((g - 1) * 1.0)), np.full(right.shape[0], 0.1 / ((g - 1) * 0.125))])
    h = np.concatenate([np.full(left.shape[0], a.eta / R), np.full(right.shape[0], a.eta * 2.0 / R)])
    write_ic(a.out, x, m, u, h, [2.0, 0.5, 0.5], 3)
    print(a.out, n)


if __name__ == "__main__":
    main()
