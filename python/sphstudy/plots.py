"""The study's figures: the front over all configurations, and error against N per configuration.

Labels are numbers keyed to the report's tables (settings strings on a log-log cloud overlap);
legends sit outside the axes.
"""
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .report import COST_LABEL, config_name  # noqa: E402

PNG_META = {"Software": None}  # no matplotlib version in the file: the same data, the same PNG


def pareto(table, front, path):
    cs = table.configs
    fig, ax = plt.subplots(figsize=(7.5, 5))
    fam = table.families()
    # Colour and name the families with a point on the front (and the base); the others are grey.
    named = [lab for lab in fam if lab == "base" or any(cs[i]["label"] == lab for i in front)]
    for label, members in fam.items():
        ok = [c for c in members if c["error"] and c["cost"]]
        if not ok:
            continue
        k = named.index(label) if label in named else None
        ax.plot([c["cost"] for c in ok], [c["error"] for c in ok], "o-", ms=3, lw=0.8 if k is None else 1.2,
                alpha=0.35 if k is None else 0.8, color="0.6" if k is None else "C%d" % (k % 10),
                label=label if k is not None else None)
    ax.plot([], [], "o-", color="0.6", lw=0.8, ms=3, label="others (report's tables)")
    fc = [cs[i] for i in front]
    ax.step([c["cost"] for c in fc], [c["error"] for c in fc], where="post", color="k", lw=1.5, label="front")
    ax.plot([c["cost"] for c in fc], [c["error"] for c in fc], "s", color="k", ms=5)
    for k, c in enumerate(fc, 1):
        ax.annotate(str(k), (c["cost"], c["error"]), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(COST_LABEL[table.study.cost])
    ax.set_ylabel("%s (%s)" % (table.study.error, table.study.metrics[table.study.error]))
    ax.set_title("%s: error against cost (numbers: the report's front table)" % table.study.name, fontsize=10)
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    fig.savefig(path, dpi=110, bbox_inches="tight", metadata=PNG_META)
    plt.close(fig)


def convergence(table, fits, path):
    if not fits:
        return
    fig, ax = plt.subplots(figsize=(7.5, 5))
    for k, f in enumerate(fits[:12]):
        cs = f["configs"]
        n = [c["n"] for c in cs]
        err = [c["error"] for c in cs]
        bars = [c["error_std"] or 0.0 for c in cs]
        p = "p = %.2f" % f["p"] if f["p"] is not None else ""
        ax.errorbar(n, err, yerr=bars if any(bars) else None, fmt="o-", ms=3, lw=1, capsize=2,
                    color="C%d" % (k % 10), label="%s (%s)" % (f["label"], p))
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("particles N")
    ax.set_ylabel(table.study.error)
    ax.set_title("%s: error against resolution (error bars: realisations)" % table.study.name, fontsize=10)
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    fig.savefig(path, dpi=110, bbox_inches="tight", metadata=PNG_META)
    plt.close(fig)


__all__ = ["pareto", "convergence", "config_name"]
