#!/usr/bin/python3
"""Unit test of the study engine (python/sphstudy) on synthetic data: the Pareto front with ties,
duplicates and dominated points; power-law fits recovering a known order; the cost to a target; main
effects; the metric expressions' sandbox; a study file's expansion and cache keys. No runs."""
import math
import os
import sys
import tempfile
import threading
import unittest

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "python"))

from sphstudy import analysis, glass, metrics, spec  # noqa: E402


class Front(unittest.TestCase):
    def test_dominated_points_leave(self):
        costs = [1, 2, 3, 4, 2.5]
        errs = [1.0, 0.5, 0.6, 0.1, 0.5]
        # (3, 0.6) is dominated by (2, 0.5); (2.5, 0.5) by (2, 0.5) (equal error, more cost)
        self.assertEqual(analysis.pareto_front(costs, errs), [0, 1, 3])

    def test_duplicates_both_stay(self):
        costs = [1, 1, 2]
        errs = [0.5, 0.5, 0.1]
        self.assertEqual(analysis.pareto_front(costs, errs), [0, 1, 2])

    def test_equal_cost_keeps_the_lower_error(self):
        costs = [1, 1, 1]
        errs = [0.3, 0.2, 0.2]
        self.assertEqual(analysis.pareto_front(costs, errs), [1, 2])

    def test_missing_values_never_on_front(self):
        costs = [1, None, 2, float("nan")]
        errs = [0.5, 0.01, 0.4, 0.001]
        self.assertEqual(analysis.pareto_front(costs, errs), [0, 2])

    def test_random_front_is_exactly_the_nondominated_set(self):
        rng = np.random.default_rng(3)
        c = list(np.round(rng.uniform(1, 10, 200), 1))
        e = list(np.round(rng.uniform(0.01, 1, 200), 2))
        front = set(analysis.pareto_front(c, e))
        for i in range(200):
            dominated = any(c[j] <= c[i] and e[j] <= e[i] and (c[j] < c[i] or e[j] < e[i]) for j in range(200))
            self.assertEqual(i in front, not dominated, i)


class Fits(unittest.TestCase):
    def test_known_order_two_recovered(self):
        rng = np.random.default_rng(1)
        for dim in (1, 2, 3):
            n = np.array([16, 32, 64, 128, 256]) ** dim
            err = 3.0 * n ** (-2.0 / dim) * np.exp(rng.normal(0, 0.02, len(n)))  # 2% scatter
            p, dp, fit = analysis.convergence_order(n, err, dim)
            self.assertLess(abs(p - 2.0), 0.05, (dim, p))
            self.assertIsNotNone(dp)
            self.assertLess(dp, 0.05)

    def test_exact_power_law_has_zero_uncertainty(self):
        n = [100, 400, 1600]
        p, dp, _ = analysis.convergence_order(n, [x ** -1.0 for x in n], 1)
        self.assertAlmostEqual(p, 1.0, places=12)
        self.assertLess(dp, 1e-10)

    def test_two_points_give_no_uncertainty(self):
        p, dp, _ = analysis.convergence_order([10, 100], [1.0, 0.01], 1)
        self.assertAlmostEqual(p, 2.0)
        self.assertIsNone(dp)

    def test_cost_exponent_and_target(self):
        n = np.array([1e3, 8e3, 64e3])
        cost = 2e-5 * n ** (4.0 / 3.0)
        err = 0.5 * n ** (-1.0 / 3.0)
        q, dq, cf = analysis.cost_exponent(n, cost)
        self.assertAlmostEqual(q, 4.0 / 3.0, places=10)
        _, _, ef = analysis.convergence_order(n, err, 3)
        n_eps, c_eps, extrap = analysis.cost_to_target(ef, cf, 0.5 * 8e3 ** (-1.0 / 3.0))
        self.assertAlmostEqual(n_eps / 8e3, 1.0, places=8)
        self.assertAlmostEqual(c_eps / (2e-5 * 8e3 ** (4.0 / 3.0)), 1.0, places=8)
        self.assertFalse(extrap)
        self.assertTrue(analysis.cost_to_target(ef, cf, 1e-4)[2])  # beyond the measured N

    def test_error_that_does_not_fall_has_no_target(self):
        _, _, ef = analysis.convergence_order([10, 100, 1000], [0.1, 0.1, 0.2], 1)
        _, _, cf = analysis.cost_exponent([10, 100, 1000], [1, 10, 100])
        self.assertIsNone(analysis.cost_to_target(ef, cf, 0.01))

    def test_single_point_or_zero_error_is_no_fit(self):
        self.assertFalse(analysis.PowerFit([10], [1]).ok)
        self.assertFalse(analysis.PowerFit([10, 10], [1, 2]).ok)
        self.assertFalse(analysis.PowerFit([10, 20], [0.0, 1.0]).ok)


class Dominance(unittest.TestCase):
    def test_cheapest_reaching(self):
        rows = [{"error": 0.1, "cost": 5}, {"error": 0.05, "cost": 7}, {"error": 0.2, "cost": 1},
                {"error": 0.05, "cost": 6}]
        self.assertEqual(analysis.cheapest_reaching(rows, 0.1)["cost"], 5)
        self.assertEqual(analysis.cheapest_reaching(rows, 0.05)["cost"], 6)
        self.assertIsNone(analysis.cheapest_reaching(rows, 0.01))

    def test_main_effects_are_matched_pair_means(self):
        rows = []
        for res in ("16", "32"):
            for k, (ke, kc) in {"m4": (1.0, 1.0), "c4": (0.5, 2.0)}.items():
                for t, (te, tc) in {"kdk": (1.0, 1.0), "rk4": (0.9, 4.0)}.items():
                    rows.append({"point": {"R": res, "kernel": k, "ts": t},
                                 "error": (0.1 if res == "16" else 0.05) * ke * te, "cost": 3.0 * kc * tc})
        eff = analysis.main_effects(rows, ["R", "kernel", "ts"], {"R": "16", "kernel": "m4", "ts": "kdk"},
                                    skip=("R",))
        er, cr, pairs = eff["kernel"]["c4"]
        self.assertAlmostEqual(er, 0.5)
        self.assertAlmostEqual(cr, 2.0)
        self.assertEqual(pairs, 4)
        self.assertAlmostEqual(eff["ts"]["rk4"][1], 4.0)
        self.assertNotIn("R", eff)

    def test_default_targets_inside_range(self):
        t = analysis.default_targets([0.001, 0.01, 0.1, 1.0], 3)
        self.assertEqual(len(t), 3)
        self.assertTrue(all(0.001 <= x <= 1.0 for x in t))
        self.assertEqual(t, sorted(t, reverse=True))
        # the tightest is one the best run reaches (rounded up, not to the nearest)
        self.assertGreaterEqual(min(analysis.default_targets([0.315, 0.4, 0.5, 0.7])), 0.315)


class Metrics(unittest.TestCase):
    S = {"errors": {"L1": 0.02, "nu": -3e-5, "orbits": 2.5}, "steps": 10}

    def test_paths_and_arithmetic(self):
        self.assertEqual(metrics.evaluate("errors.L1", self.S), 0.02)
        self.assertAlmostEqual(metrics.evaluate("abs(errors.nu) * 2", self.S), 6e-5)
        self.assertAlmostEqual(metrics.evaluate("1 / errors.orbits", self.S), 0.4)
        self.assertAlmostEqual(metrics.evaluate("abs(errors.L1 / 0.01 - 1)", self.S), 1.0)

    def test_refuses_code_and_missing_paths(self):
        for bad in ("__import__('os')", "errors.L1.__class__()", "[1]", "lambda: 1", "errors.L1 if 1 else 2"):
            with self.assertRaises(metrics.MetricError, msg=bad):
                metrics.check(bad)
        with self.assertRaises(metrics.MetricError):
            metrics.evaluate("errors.missing", self.S)
        with self.assertRaises(metrics.MetricError):
            metrics.evaluate("errors.L1 / 0", self.S)


STUDY = """
name: t
base: base.opts
options: {output_interval: 1e9}
axes:
  scene_resolution: [8, 16]
  kernel: {m4: {sph_kernel: m4, sph_eta: 1.2}, c4: {sph_kernel: wendland_c4, sph_eta: 1.6}}
  ts_type: [kdk, rk]
designs:
  kernels: [scene_resolution, kernel]
  integrators: {scene_resolution: [8], ts_type: all}
metrics: {L1: errors.L1}
realisations: {count: 2, options: {scene_jitter: 0.01}}
quick: {axes: {scene_resolution: [8]}, realisations: {count: 1}}
"""


class Spec(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp()
        with open(os.path.join(self.dir, "base.opts"), "w") as f:
            f.write("# base\n-scene sod\n-dim 3 # inline comment\n-scene_resolution 32\n")
        self.path = os.path.join(self.dir, "t.yaml")
        with open(self.path, "w") as f:
            f.write(STUDY)

    def test_designs_expand_without_duplicates(self):
        s = spec.Study(self.path, self.dir)
        pts = s.points()
        # kernels: 2 x 2; integrators: 1 x 2 of which (8, m4, kdk) is shared: 5 distinct points
        self.assertEqual(len(pts), 5)
        self.assertEqual(len(s.runs()), 10)  # two realisations each
        self.assertEqual(s.differs({"scene_resolution": "16", "kernel": "c4", "ts_type": "kdk"}), "kernel c4")

    def test_options_and_keys(self):
        s = spec.Study(self.path, self.dir)
        r = s.runs()[0]
        opts = dict(r.options)
        self.assertEqual(opts["scene"], "sod")
        self.assertEqual(opts["dim"], "3")
        self.assertEqual(opts["scene_resolution"], "8")  # the axis overrides the base file
        self.assertEqual(opts["scene_seed"], "1")
        self.assertEqual(opts["scene_jitter"], "0.01")
        keys = {x.key("abc") for x in s.runs()}
        self.assertEqual(len(keys), 10)
        self.assertNotEqual(r.key("abc"), r.key("abd"))  # another binary, another key
        self.assertEqual(r.key("abc"), spec.Study(self.path, self.dir).runs()[0].key("abc"))

    def test_quick_replaces_axes_and_realisations(self):
        s = spec.Study(self.path, self.dir, quick=True)
        self.assertEqual(s.axis("scene_resolution").labels, ["8"])
        self.assertEqual(len(s.runs()), 3)

    def test_bad_study_files_name_the_entry(self):
        for text, word in [("axes: {}\nmetrics: {a: b}", "no axes"),
                           ("axes: {x: [1]}\nmetrics: {a: b}\ndesigns: {d: [y]}", "unknown axes"),
                           ("axes: {x: [1]}\nmetrics: {a: b}\ncost: money", "cost money"),
                           ("axes: {x: [1, 1]}\nmetrics: {a: b}", "twice"),
                           ("axes: {x: [1]}\nmetrics: {a: b}\nbase: nothere.opts", "not found"),
                           ("axes: {x: [1]}\nmetrics: {a: b}\nunpublished: [d]", "unpublished names unknown")]:
            with open(self.path, "w") as f:
                f.write(text)
            with self.assertRaises(spec.StudyError) as cm:
                spec.Study(self.path, self.dir)
            self.assertIn(word, str(cm.exception))


class Glass(unittest.TestCase):
    def test_names_become_make_glass_arguments(self):
        self.assertEqual(glass.settings("glass:dim=2,n=64,kernel=m4,eta=1.2348,max_step=2"),
                         ["--dim", "2", "--n", "64", "--kernel", "m4", "--eta", "1.2348", "--max-step", "2"])
        for bad in ("glass:dim", "glass:dim=2,,n=4", "glass:=3"):
            with self.assertRaises(glass.GlassError):
                glass.settings(bad)

    def test_only_glass_names_are_resolved(self):
        made = []
        real, glass.make = glass.make, lambda name, *a: made.append(name) or "/tiles/" + name[6:]
        try:
            out = glass.resolve(["-scene_glass", "glass:dim=2,n=8", "-x", "glassy"], "sph", ".", 1, threading.Lock())
        finally:
            glass.make = real
        self.assertEqual(out, ["-scene_glass", "/tiles/dim=2,n=8", "-x", "glassy"])
        self.assertEqual(made, ["glass:dim=2,n=8"])


if __name__ == "__main__":
    unittest.main(verbosity=1)
