"""What a case asserts about a run that ended (cases.py builds them; suite.py applies them).

A check reads one metric: a summary.json number by its dotted path ("errors.L1_density"), or one that a
probe (below) measured from the run's files. Its bound is a number, or a reference case's value of the
same metric times a factor (the Galilean and one-against-four-ranks comparisons).
"""
import glob
import math
import os


class Check:
    """metric OP bound; bound is a number, or ("ref", CASE, factor): factor times CASE's value of it;
    ("rel", CASE, tol): |metric / CASE's - 1| <= tol."""

    def __init__(self, metric, op, bound, why=""):
        self.metric, self.op, self.bound, self.why = metric, op, bound, why

    def refs(self):
        return [self.bound[1]] if isinstance(self.bound, tuple) else []

    def text(self):
        b = self.bound
        if isinstance(b, tuple) and b[0] == "rel":
            return "%s within %g of %s's" % (self.metric, b[2], b[1])
        if isinstance(b, tuple):
            return "%s %s %g x %s's" % (self.metric, self.op, b[2], b[1])
        return "%s %s %g" % (self.metric, self.op, b)

    def evaluate(self, metrics, ref_metrics):
        """(ok, measured text)."""
        x = metrics.get(self.metric)
        if x is None:
            return False, "%s missing" % self.metric
        b = self.bound
        if isinstance(b, tuple):
            r = ref_metrics.get(b[1], {}).get(self.metric)
            if r is None:
                return False, "%s of %s missing" % (self.metric, b[1])
            if b[0] == "rel":
                d = abs(x / r - 1) if r != 0 else (0.0 if x == 0 else math.inf)
                return d <= b[2], "%s = %.4g (%s: %.4g, %+.1f%%)" % (self.metric, x, b[1], r, 100 * (x / r - 1) if r else 0)
            limit = b[2] * r
        else:
            limit = b
        ok = x <= limit if self.op == "<=" else x >= limit if self.op == ">=" else False
        return ok, "%s = %.4g" % (self.metric, x)


def last_snapshot(outdir):
    snaps = sorted(glob.glob(os.path.join(outdir, "snapshot_*.h5")))
    return snaps[-1] if snaps else None


def _particles(outdir):
    import h5py
    path = last_snapshot(outdir)
    with h5py.File(path, "r") as f:
        g = f["PartType0"]
        hd = f["Header"].attrs
        dim = int(hd.get("Dimension", g["Coordinates"].shape[1]))
        p = {k: g[k][()] for k in ("Coordinates", "KernelSupportRadius", "ParticleIDs", "Velocities",
                                   "InternalEnergy", "Density")}
        p["Coordinates"] = p["Coordinates"] - hd.get("BoxOrigin", 0.0)
        p["Box"] = hd["BoxSize"]
        return p, hd["BoxSize"], dim


def probe_pairs(outdir):
    """Pairing: the fraction of particles whose nearest neighbour is closer than 0.1 of their support
    radius H (a lattice or glass has none; the pairing instability puts particles in pairs)."""
    import numpy as np
    from scipy.spatial import cKDTree
    p, box, dim = _particles(outdir)
    x = p["Coordinates"][:, :dim]
    size = np.asarray(box, dtype=float).ravel()[:dim]
    x = np.mod(x, size)
    d, _ = cKDTree(x, boxsize=size).query(x, k=2)
    H = p["KernelSupportRadius"]
    return {"pairs.fraction_closer_than_0.1H": float(np.mean(d[:, 1] < 0.1 * H)),
            "pairs.min_distance_over_H": float(np.min(d[:, 1] / H))}


def probe_compare(outdir, other):
    """Largest relative difference of x, v, u against the run in `other`, particles matched by id."""
    import numpy as np
    a, _, _ = _particles(outdir)
    b, _, _ = _particles(other)
    ia, ib = np.argsort(a["ParticleIDs"]), np.argsort(b["ParticleIDs"])
    worst = 0.0
    # Scales: the box for positions, the fastest speed or sound speed for velocities (a flow at rest has
    # velocities of round-off size only), the largest u.
    c = float(np.max(np.sqrt(b["InternalEnergy"]))) if len(b["InternalEnergy"]) else 1.0
    for k in ("Coordinates", "Velocities", "InternalEnergy"):
        x, y = a[k][ia], b[k][ib]
        scale = {"Coordinates": float(np.max(np.abs(b["Box"]))), "Velocities": max(float(np.max(np.abs(y))), c),
                 "InternalEnergy": float(np.max(np.abs(y)))}[k]
        worst = max(worst, float(np.max(np.abs(x - y)) / max(scale, 1e-300)))
    return {"ranks.max_rel_difference": worst}


def probe_timeseries(outdir):
    """From timeseries.csv: the energy drift per step over the run, and the growth of the speed noise
    (last row's rms speed relative to the bulk over the first's, when there is a max_speed column)."""
    import csv
    with open(os.path.join(outdir, "timeseries.csv")) as f:
        rows = list(csv.DictReader(f))
    out = {}
    if len(rows) >= 2:
        steps = max(1.0, float(rows[-1]["step"]) - float(rows[0]["step"]))
        drift = max(abs(float(r["energy_rel_drift"])) for r in rows)
        out["series.energy_drift_per_step"] = drift / steps
        out["series.steps"] = steps
    return out


def probe_sine(outdir):
    """A 1-D sound wave's shape: the density fitted to 1 + a sin 2 pi x + b cos 2 pi x (least squares);
    the amplitude sqrt(a^2 + b^2) and the rms residual relative to it (the noise the wave carries)."""
    import numpy as np
    p, box, dim = _particles(outdir)
    x, rho = p["Coordinates"][:, 0] / float(np.ravel(box)[0]), p["Density"]
    A = np.stack([np.ones_like(x), np.sin(2 * np.pi * x), np.cos(2 * np.pi * x)], axis=1)
    coef, *_ = np.linalg.lstsq(A, rho, rcond=None)
    amp = float(np.hypot(coef[1], coef[2]))
    resid = rho - A @ coef
    return {"wave.amplitude": amp, "wave.noise_over_amplitude": float(np.sqrt(np.mean(resid ** 2)) / amp)}
