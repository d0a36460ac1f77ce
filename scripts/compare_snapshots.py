#!/usr/bin/python3
"""Compare two snapshots particle by particle (matched by ParticleIDs).

Usage: compare_snapshots.py a.h5 b.h5 [--fields Coordinates,Velocities,InternalEnergy]
Prints the maximum relative difference per field and exits 1 if the particle sets differ.
"""
import argparse
import sys

import h5py
import numpy as np


def load(path, fields):
    with h5py.File(path, "r") as f:
        ids = f["PartType0/ParticleIDs"][:]
        order = np.argsort(ids)
        data = {k: f["PartType0/" + k][:][order] for k in fields}
        box = f["Header"].attrs["BoxSize"]
    return ids[order], data, box


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("a")
    p.add_argument("b")
    p.add_argument("--fields", default="Coordinates,Velocities,InternalEnergy")
    args = p.parse_args()
    fields = args.fields.split(",")
    ia, da, box = load(args.a, fields)
    ib, db, _ = load(args.b, fields)
    if ia.shape != ib.shape or np.any(ia != ib):
        print("particle sets differ: %d vs %d particles" % (ia.size, ib.size))
        return 1
    if np.unique(ia).size != ia.size:
        print("duplicate particle ids")
        return 1
    for k in fields:
        a, b = da[k], db[k]
        d = a - b
        if k == "Coordinates":  # periodic wrap-around counts as equal
            for ax in range(d.shape[1]):
                if box[ax] > 0:
                    d[:, ax] -= box[ax] * np.round(d[:, ax] / box[ax])
        scale = np.max(np.abs(a)) if np.max(np.abs(a)) > 0 else 1.0
        print("%-16s max|diff| = %.3e  relative %.3e" % (k, np.max(np.abs(d)), np.max(np.abs(d)) / scale))
    return 0


if __name__ == "__main__":
    sys.exit(main())
