"""The analysis of a study: Pareto front, power-law fits, cost to a target error, dominance, main effects.

Everything here works on plain numbers (no runs, no files), so tests/unit_study.py checks it on
synthetic data. A "configuration" is a study point without its resolution; its runs across
resolutions give the fits. Errors and costs are positive; fits are least squares in log-log space.
"""
import math

import numpy as np


def pareto_front(costs, errors):
    """Indices of the non-dominated points, ordered by cost (then error, then index).

    A point is dominated if another has cost <= and error <= with at least one strictly smaller.
    Exact duplicates dominate neither each other: both stay on the front. Points with a missing
    (None or NaN) error or cost are never on it."""
    pts = [(c, e, i) for i, (c, e) in enumerate(zip(costs, errors))
           if c is not None and e is not None and math.isfinite(c) and math.isfinite(e)]
    pts.sort()
    front, best = [], math.inf
    k = 0
    while k < len(pts):
        # every point of the same cost: those with the least error among them may be on the front
        j = k
        while j < len(pts) and pts[j][0] == pts[k][0]:
            j += 1
        e_min = pts[k][1]
        if e_min < best:
            front += [p[2] for p in pts[k:j] if p[1] == e_min]
            best = e_min
        k = j
    return front


class PowerFit:
    """y = A x^s fitted in log-log space: slope s with its standard error (None from two points)."""

    def __init__(self, x, y):
        x, y = np.asarray(x, float), np.asarray(y, float)
        ok = (x > 0) & (y > 0) & np.isfinite(x) & np.isfinite(y)
        self.x, self.y = x[ok], y[ok]
        self.n = len(self.x)
        self.slope = self.intercept = self.slope_err = None
        if self.n < 2 or np.ptp(np.log(self.x)) == 0:
            return
        lx, ly = np.log(self.x), np.log(self.y)
        if self.n == 2:
            self.slope = float((ly[1] - ly[0]) / (lx[1] - lx[0]))
            self.intercept = float(ly[0] - self.slope * lx[0])
            return
        coef, cov = np.polyfit(lx, ly, 1, cov="unscaled")
        resid = ly - np.polyval(coef, lx)
        s2 = float(resid @ resid) / (self.n - 2)
        self.slope, self.intercept = float(coef[0]), float(coef[1])
        self.slope_err = math.sqrt(max(s2 * cov[0, 0], 0.0))

    @property
    def ok(self):
        return self.slope is not None

    def __call__(self, x):
        return math.exp(self.intercept + self.slope * math.log(x))

    def solve(self, y):
        """The x at which the fit reaches y (None if the fit is flat)."""
        if not self.ok or self.slope == 0:
            return None
        return math.exp((math.log(y) - self.intercept) / self.slope)


def convergence_order(n, errors, dim):
    """Order p of error ~ N^(-p/dim), and its standard error: (p, dp, fit)."""
    f = PowerFit(n, errors)
    if not f.ok:
        return None, None, f
    return -f.slope * dim, (f.slope_err * dim if f.slope_err is not None else None), f


def cost_exponent(n, costs):
    """Exponent q of cost ~ N^q, and its standard error: (q, dq, fit)."""
    f = PowerFit(n, costs)
    return (f.slope if f.ok else None), f.slope_err, f


def cost_to_target(err_fit, cost_fit, eps):
    """(N, cost, extrapolated) at which a configuration reaches error eps, from its two fits; None if the
    error does not fall with N (p <= 0) or a fit is missing."""
    if not (err_fit.ok and cost_fit.ok) or err_fit.slope >= 0:
        return None
    n = err_fit.solve(eps)
    if n is None:
        return None
    extrap = not (err_fit.x.min() <= n <= err_fit.x.max())
    return n, cost_fit(n), extrap


def cheapest_reaching(rows, eps, key_cost="cost", key_err="error"):
    """The row of least cost whose error is <= eps (ties: the first), or None."""
    best = None
    for r in rows:
        e, c = r.get(key_err), r.get(key_cost)
        if e is None or c is None or e > eps:
            continue
        if best is None or c < best[key_cost]:
            best = r
    return best


def main_effects(rows, axes, base, skip=()):
    """For each axis and each non-base label: the geometric mean over matched pairs (the same point but
    for that axis at its base label) of the error ratio and cost ratio, and the number of pairs.

    rows: dicts with 'point' ({axis: label}), 'error', 'cost'. Returns {axis: {label: (err_ratio,
    cost_ratio, pairs)}}."""
    index = {}
    for r in rows:
        index[tuple(sorted(r["point"].items()))] = r
    out = {}
    for a in axes:
        if a in skip:
            continue
        per = {}
        for r in rows:
            lab = r["point"][a]
            if lab == base[a]:
                continue
            ref = index.get(tuple(sorted(dict(r["point"], **{a: base[a]}).items())))
            if ref is None or not _positive(r, ref):
                continue
            per.setdefault(lab, []).append((math.log(r["error"] / ref["error"]),
                                            math.log(r["cost"] / ref["cost"])))
        out[a] = {lab: (math.exp(np.mean([p[0] for p in v])), math.exp(np.mean([p[1] for p in v])), len(v))
                  for lab, v in per.items()}
    return out


def _positive(*rows):
    return all(r.get("error") and r.get("cost") and r["error"] > 0 and r["cost"] > 0 for r in rows)


def default_targets(errors, count=3):
    """count target errors log-spaced inside the measured range (from the loosest to the best)."""
    e = sorted(x for x in errors if x is not None and x > 0 and math.isfinite(x))
    if not e:
        return []
    lo, hi = math.log10(e[0]), math.log10(e[len(e) // 2])
    if hi <= lo:
        return [_round_up(e[0])]
    return [_round_up(10 ** (hi - (hi - lo) * k / (count - 1))) for k in range(count)]


def _round_up(x):
    """x rounded up to two significant digits (so the tightest default target is one a run reaches)."""
    unit = 10 ** (math.floor(math.log10(x)) - 1)
    return float("%.2g" % (math.ceil(x / unit * (1 - 1e-12)) * unit))
