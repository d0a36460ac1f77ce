"""A run directory: its snapshots as a time series, its timeseries.csv and its summary.json."""
import csv
import json
import os

import h5py
import numpy as np

from .snapshot import Snapshot


def snapshots(output_dir):
    """Sorted snapshot paths of a run directory."""
    return sorted(os.path.join(output_dir, f) for f in os.listdir(output_dir)
                  if f.startswith("snapshot_") and f.endswith(".h5"))


def summary(output_dir):
    """The run's summary.json as a dict."""
    with open(os.path.join(output_dir, "summary.json")) as f:
        return json.load(f)


class Run:
    """The outputs of one run. run[i] is the i-th snapshot (opened when asked for), len(run) their
    number, run.times their times (read from the headers only), run.summary the summary.json,
    run.timeseries the columns of timeseries.csv as arrays."""

    def __init__(self, output_dir):
        if not os.path.isdir(output_dir):
            raise FileNotFoundError("sphio.Run: no run directory %s" % output_dir)
        self.dir = output_dir
        self.paths = snapshots(output_dir)

    def __len__(self):
        return len(self.paths)

    def __getitem__(self, i):
        return Snapshot(self.paths[i])

    def __iter__(self):
        return (Snapshot(p) for p in self.paths)

    @property
    def times(self):
        out = []
        for p in self.paths:
            with h5py.File(p, "r") as f:
                out.append(float(np.asarray(f["Header"].attrs["Time"]).reshape(-1)[0]))
        return np.array(out)

    @property
    def summary(self):
        return summary(self.dir)

    @property
    def timeseries(self):
        with open(os.path.join(self.dir, "timeseries.csv")) as f:
            rows = list(csv.reader(f))
        cols = np.array(rows[1:], dtype=float).reshape(-1, len(rows[0]))
        return {name: cols[:, k] for k, name in enumerate(rows[0])}

    def series(self, name, reduce=np.max):
        """(times, reduce(dataset) per snapshot), e.g. run.series("Density", np.max)."""
        return self.times, np.array([reduce(s[name]) for s in self])

    def __repr__(self):
        return "Run(%r, %d snapshots)" % (self.dir, len(self))


def entropy_change(output_dir):
    """Max over particles of |A/A0 - 1| between a run's first and last snapshot, with the entropic
    function A = u / rho^(gamma - 1) (gamma from summary.json)."""
    gamma = summary(output_dir)["method"]["gamma"]

    def entropic(s):
        o = np.argsort(s.ids)
        return s.u[o] / s.rho[o] ** (gamma - 1.0)

    run = Run(output_dir)
    return float(np.max(np.abs(entropic(run[-1]) / entropic(run[0]) - 1)))
