#!/usr/bin/python3
"""Temporal convergence order from final snapshots: temporal_order.py MIN NAME REF RUN0 RUN1 RUN2.
Error of each run = L2 norm over particles (matched by id) of the velocity and position
differences against the reference run's last snapshot; the order between successive halvings of
dt must be >= MIN for both pairs."""
import glob
import math
import sys

import h5py
import numpy as np


def last(run):
    path = sorted(glob.glob(run + "/snapshot_*.h5"))[-1]
    with h5py.File(path, "r") as f:
        ids = f["PartType0/ParticleIDs"][:]
        o = np.argsort(ids)
        return (f["Header"].attrs["Time"], f["PartType0/Coordinates"][:][o], f["PartType0/Velocities"][:][o])


def main():
    min_order, name, ref = float(sys.argv[1]), sys.argv[2], sys.argv[3]
    tr, xr, vr = last(ref)
    errs = []
    for run in sys.argv[4:]:
        t, x, v = last(run)
        if abs(t - tr) > 1e-12:
            sys.exit("FAIL %s: %s ends at t = %.15g, the reference at %.15g" % (name, run, t, tr))
        errs.append(math.sqrt(np.mean(np.sum((v - vr) ** 2, axis=1)) + np.mean(np.sum((x - xr) ** 2, axis=1))))
    orders = [math.log2(errs[k] / errs[k + 1]) for k in range(len(errs) - 1)]
    print("%s: errors %s, orders %s (required >= %g)" % (
        name, " ".join("%.3e" % e for e in errs), " ".join("%.2f" % q for q in orders), min_order))
    if min(orders) < min_order or not all(math.isfinite(q) for q in orders):
        sys.exit("FAIL %s: order %.2f < %g" % (name, min(orders), min_order))


main()
