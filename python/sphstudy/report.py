"""A study's results as runs.csv, report.md and plots (pareto.png, convergence.png).

Everything written comes from the cached results only (no clock, no load), so a second call over the
same cache writes the same runs.csv and report.md byte for byte.
"""
import csv
import math
import os

import numpy as np

from . import analysis, metrics

COST_LABEL = {"cpu_seconds": "CPU s", "core_seconds": "core s (ranks x wall)",
              "rhs_evaluations": "RHS evaluations", "particle_updates": "particle updates"}


def g(x, fmt="%.3g"):
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else fmt % x


def run_costs(res):
    """Every cost measure of one cached result (timings: the minimum over repeats) and the CPU spread."""
    t = res["timings"]
    cpu = [x["cpu"] for x in t]
    wall = [x["wall"] for x in t]
    c = res.get("counts", {})
    return {"cpu_seconds": min(cpu), "cpu_spread": (max(cpu) - min(cpu)) / min(cpu) if min(cpu) > 0 else 0.0,
            "wall_seconds": min(wall), "core_seconds": res["ranks"] * min(wall),
            "rss_mib": max(x["rss_mib"] for x in t), "repeats": len(t),
            "rhs_evaluations": c.get("rhs_evaluations"), "particle_updates": c.get("particle_updates")}


class Table:
    """The study's runs (one row each) and configurations (realisations averaged)."""

    def __init__(self, study, results, reference=None):
        self.study, self.reference = study, reference
        self.rows, self.failed = [], []
        for res in results:
            if res is None:
                continue
            if res["status"] != "ok":
                self.failed.append(res)
                continue
            row = {"run": res["key"], "point": res["point"], "realisation": res["realisation"],
                   "res": res, "n": res["counts"]["n_particles"]}
            row.update(run_costs(res))
            values = self._metrics(res)
            row.update({"m_" + k: v for k, v in values.items()})
            row["error"], row["cost"] = values[study.error], row[study.cost]
            self.rows.append(row)
        self.configs = self._aggregate()

    def _metrics(self, res):
        """The study's metrics of one run; `ref.` paths read the reference run's summary. A metric that
        cannot be evaluated (a path the scene does not write, a division by zero) is None."""
        summary = dict(res["summary"])
        if self.reference is not None:
            summary["ref"] = self.reference
        out = {}
        for name, expr in self.study.metrics.items():
            try:
                out[name] = metrics.evaluate(expr, summary)
            except metrics.MetricError:
                out[name] = None
        return out

    def _aggregate(self):
        groups = {}
        for r in self.rows:
            groups.setdefault(tuple(r["point"][a.name] for a in self.study.axes), []).append(r)
        out = []
        for key, rs in groups.items():
            errs = [r["error"] for r in rs if r["error"] is not None]
            costs = [r["cost"] for r in rs if r["cost"] is not None]
            out.append({"point": rs[0]["point"], "label": self.study.differs(rs[0]["point"]),
                        "n": rs[0]["n"], "runs": [r["run"] for r in rs],
                        "error": float(np.mean(errs)) if errs else None,
                        "error_std": float(np.std(errs, ddof=1)) if len(errs) > 1 else None,
                        "cost": float(np.mean(costs)) if costs else None,
                        "particle_updates": rs[0]["particle_updates"],
                        "cpu_spread": max(r["cpu_spread"] for r in rs) if max(r["repeats"] for r in rs) > 1
                        else None,
                        "code_seconds": float(np.mean([r["res"]["counts"]["wall_in_code"] * r["res"]["ranks"]
                                                       for r in rs]))})
        return out

    def base_point(self):
        return {a.name: a.base for a in self.study.axes}

    def is_base(self, c):
        return c["label"] == "base"

    def resolution_label(self, c):
        return c["point"][self.study.resolution] if self.study.resolution else ""

    def families(self):
        """Configurations grouped across resolution: {label: [config, ...] sorted by N}."""
        fam = {}
        for c in self.configs:
            fam.setdefault(c["label"], []).append(c)
        return {k: sorted(v, key=lambda c: c["n"]) for k, v in fam.items()}


def write_csv(table, path):
    study = table.study
    metric_cols = list(study.metrics)
    cols = (["run"] + [a.name for a in study.axes] + ["realisation", "n_particles", "steps", "rhs_evaluations",
            "particle_updates", "cpu_seconds", "cpu_spread", "repeats", "wall_seconds", "core_seconds",
            "rss_mib"] + metric_cols + ["status", "git", "cpu_model", "cpu_flags", "date", "command"])
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(cols)
        for r in table.rows:
            res = r["res"]
            w.writerow([r["run"]] + [r["point"][a.name] for a in study.axes] +
                       [r["realisation"], r["n"], res["counts"]["steps"], r["rhs_evaluations"],
                        r["particle_updates"], "%.4g" % r["cpu_seconds"], "%.3f" % r["cpu_spread"],
                        r["repeats"], "%.4g" % r["wall_seconds"], "%.4g" % r["core_seconds"],
                        "%.1f" % r["rss_mib"]] +
                       [_num(r["m_" + m]) for m in metric_cols] +
                       ["ok", res["binary"], res["cpu"]["model"], res["cpu"]["flags"], res["date"], res["command"]])
        for res in table.failed:
            w.writerow([res["key"]] + [res["point"][a.name] for a in study.axes] + [res["realisation"]] +
                       [""] * (11 + len(metric_cols)) +
                       [res["status"], res["binary"], res["cpu"]["model"], res["cpu"]["flags"], res["date"],
                        res["command"]])


def _num(x):
    return "" if x is None else "%.6g" % x


def fits(table):
    """Per family with >= 2 resolutions: (label, configs, p, dp, err_fit, q, dq, cost_fit, q_updates)."""
    out = []
    for label, cs in table.families().items():
        cs = [c for c in cs if c["error"] and c["cost"]]
        if len(cs) < 2:
            continue
        n = [c["n"] for c in cs]
        p, dp, ef = analysis.convergence_order(n, [c["error"] for c in cs], table.study.dim)
        q, dq, cf = analysis.cost_exponent(n, [c["cost"] for c in cs])
        qu, _, _ = analysis.cost_exponent(n, [c["particle_updates"] for c in cs])
        qc, _, _ = analysis.cost_exponent(n, [c["code_seconds"] for c in cs])
        out.append({"label": label, "configs": cs, "p": p, "dp": dp, "err_fit": ef, "q": q, "dq": dq,
                    "cost_fit": cf, "q_updates": qu, "q_code": qc})
    return out


def targets_of(table):
    return table.study.targets or analysis.default_targets([c["error"] for c in table.configs])


def dominance(table):
    """Per target: (eps, cheapest config reaching it, cheapest base config reaching it)."""
    base = [c for c in table.configs if table.is_base(c)]
    return [(eps, analysis.cheapest_reaching(table.configs, eps), analysis.cheapest_reaching(base, eps))
            for eps in targets_of(table)]


def config_name(table, c):
    res = table.resolution_label(c)
    return "%s%s" % (c["label"], (", %s %s" % (_short(table.study.resolution), res)) if res else "")


def _short(name):
    return "R" if name == "scene_resolution" else name


def write_report(table, out_dir, command, figures=True):
    study = table.study
    lines = ["# Study %s: %s" % (study.name, study.title), ""]
    if study.about:
        lines += [study.about, ""]
    rows = table.rows
    cpu_total = sum(sum(t["cpu"] for t in r["res"]["timings"]) for r in rows)
    gits = sorted({r["res"]["binary"] for r in rows})
    cpus = sorted({"%s (family %s model %s; %s)" % (r["res"]["cpu"]["model"], r["res"]["cpu"]["family"],
                                                    r["res"]["cpu"]["model_number"], r["res"]["cpu"]["flags"])
                   for r in rows})
    lines += ["- Command: `%s`" % command,
              "- Study file: `%s`; base options: `%s`" % (os.path.relpath(study.path, study.root), study.base_file),
              "- Binary: %s; CPU: %s" % (", ".join(gits) or "—", "; ".join(cpus) or "—"),
              "- Runs: %d ok, %d failed; CPU time of the study: %.0f s (all repeats)" % (len(rows), len(table.failed),
                                                                                      cpu_total),
              "- Error: `%s` = `%s`; cost: %s (timings: the minimum of each run's repeats)"
              % (study.error, study.metrics[study.error], COST_LABEL[study.cost]), ""]
    lines += _front_section(table, figures) + _fit_section(table, figures) + _dominance_section(table)
    lines += _effects_section(table) + _failed_section(table)
    text = "\n".join(lines).rstrip() + "\n"
    with open(os.path.join(out_dir, "report.md"), "w") as f:
        f.write(text)
    if figures:
        from . import plots
        plots.pareto(table, analysis.pareto_front([c["cost"] for c in table.configs],
                                                  [c["error"] for c in table.configs]),
                     os.path.join(out_dir, "pareto.png"))
        plots.convergence(table, fits(table), os.path.join(out_dir, "convergence.png"))
    return text


def _front_section(table, figures):
    cs = table.configs
    front = analysis.pareto_front([c["cost"] for c in cs], [c["error"] for c in cs])
    out = ["## Pareto front (error against %s)" % COST_LABEL[table.study.cost], ""]
    if figures:
        out += ["![front](pareto.png)", ""]
    out += ["| # | settings (differing from the base) | N | error | ± (realisations) | cost | repeat spread | run |",
            "|---|---|---|---|---|---|---|---|"]
    for k, i in enumerate(front, 1):
        c = cs[i]
        spread = "—" if c["cpu_spread"] is None else "%.0f%%" % (100 * c["cpu_spread"])
        out.append("| %d | %s | %d | %s | %s | %s | %s | %s |" % (k, config_name(table, c), c["n"], g(c["error"]),
                                                               g(c["error_std"]), g(c["cost"]), spread, c["runs"][0]))
    return out + ["", "%d of %d configurations are on the front." % (len(front), len(cs)), ""]


def _fit_section(table, figures):
    fs = fits(table)
    if not fs:
        return []
    study, targets = table.study, targets_of(table)
    out = ["## Convergence order and cost exponent", "",
           "error ∝ N^(−p/%d), cost ∝ N^q (least squares in log–log; ± is the slope's standard error, — from two "
           "points); q_upd is the exponent of the particle updates, q_run that of the run's own time (the summary's "
           "wall_seconds x ranks: without the process start-up and MPI/PETSc initialisation, ~0.1-0.2 s, which the "
           "CPU seconds include and which flattens q at small N). Cost to reach ε from the two fits "
           "(* extrapolated beyond the measured N; † more than 10× beyond it, not given; — the error does not "
           "fall with N: p ≤ 0 or p within two standard errors of 0)." % study.dim, ""]
    if figures:
        out += ["![convergence](convergence.png)", ""]
    out += ["| configuration | N | p | q | q_upd | q_run | " + " | ".join("cost to ε=%s" % g(e) for e in targets) + " |",
            "|---|---|---|---|---|---|" + "---|" * len(targets)]
    for f in fs:
        ns = [c["n"] for c in f["configs"]]
        cells = [_target_cell(f, eps, ns) for eps in targets]
        out.append("| %s | %d–%d | %s ± %s | %s ± %s | %s | %s | %s |" % (
            f["label"], min(ns), max(ns), g(f["p"], "%.2f"), g(f["dp"], "%.2f"), g(f["q"], "%.2f"),
            g(f["dq"], "%.2f"), g(f["q_updates"], "%.2f"), g(f["q_code"], "%.2f"), " | ".join(cells)))
    off = [f for f in fs if f["q"] is not None and f["q_updates"] and abs(f["q"] / f["q_updates"] - 1) > 0.1]
    if off:
        out += ["", "Where q is more than 10% from q_upd the cost per particle update is not constant over the "
                "range: it changes as N^(q − q_upd), " + ", ".join("%s %+.2f" % (f["label"], f["q"] - f["q_updates"])
                                                                  for f in off[:6]) + (", …" if len(off) > 6 else "") +
                ". A negative exponent is the fixed cost of a run (start-up, set-up) and of a step (the "
                "integrator, neighbour-list rebuilds, halo exchange) spread over more particles; the study's notes "
                "(docs/results.md) say which."]
    return out + [""]


def _target_cell(f, eps, ns):
    """The cost to reach eps from a family's fits, as the table shows it."""
    p, dp = f["p"], f["dp"]
    if p is None or p <= 0 or (dp is not None and p < 2 * dp):
        return "—"
    t = analysis.cost_to_target(f["err_fit"], f["cost_fit"], eps)
    if t is None:
        return "—"
    if max(t[0] / max(ns), min(ns) / t[0]) > 10:
        return "†"
    return g(t[1]) + ("*" if t[2] else "")


def _dominance_section(table):
    out = ["## Cheapest choice per target error", "",
           "Among the measured runs: the cheapest reaching ε, and the cheapest run of the base settings that does.", "",
           "| ε | cheapest | error | cost | run | base's cheapest | base cost | base / cheapest |",
           "|---|---|---|---|---|---|---|---|"]
    for eps, best, base in dominance(table):
        if best is None:
            out.append("| %s | none reaches it | | | | | | |" % g(eps))
            continue
        ratio = g(base["cost"] / best["cost"], "%.2f") + "×" if base else "—"
        out.append("| %s | %s | %s | %s | %s | %s | %s | %s |" % (
            g(eps), config_name(table, best), g(best["error"]), g(best["cost"]), best["runs"][0],
            config_name(table, base) if base else "does not reach it", g(base["cost"]) if base else "—", ratio))
    return out + [""]


def _effects_section(table):
    study = table.study
    eff = analysis.main_effects(table.configs, [a.name for a in study.axes], table.base_point(),
                                skip=(study.resolution,))
    rows = [(a, lab, v) for a in [x.name for x in study.axes] if a in eff
            for lab in study.axis(a).labels if lab in eff[a] for v in [eff[a][lab]]]
    if not rows:
        return []
    out = ["## Main effects", "",
           "Switching one knob from its base value, all else equal: geometric mean over the matched pairs of the "
           "error ratio and the cost ratio.", "",
           "| axis | value (base) | error × | cost × | pairs |", "|---|---|---|---|---|"]
    for a, lab, (er, cr, n) in rows:
        out.append("| %s | %s (%s) | %s | %s | %d |" % (a, lab, study.axis(a).base, g(er), g(cr), n))
    return out + [""]


def _failed_section(table):
    if not table.failed:
        return []
    out = ["## Runs that stopped", "", "| settings | status | message | run |", "|---|---|---|---|"]
    for res in table.failed:
        c = {"label": table.study.differs(res["point"]), "point": res["point"]}
        out.append("| %s | %s | %s | %s |" % (config_name(table, c), res["status"],
                                             res.get("message", "").replace("|", "/"), res["key"]))
    return out + [""]
