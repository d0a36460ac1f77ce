"""docs/tradeoffs.md: the published map, one section per study, and the "what to pick" table.

Each study's runs.csv and figures are copied next to it (docs/tradeoffs/NAME_*), so every cell of
the tables names a run that a row of a committed runs.csv holds.
"""
import os
import shutil

from . import analysis, report


def _pick(table):
    """The front's choices at low / medium / high accuracy: the cheapest run reaching the study's
    loosest, middle and tightest target (targets sorted from loose to tight)."""
    eps = sorted(report.targets_of(table), reverse=True)
    if not eps:
        return []
    chosen = [eps[0], eps[len(eps) // 2], eps[-1]] if len(eps) >= 3 else (eps * 3)[:3]
    return [(e, analysis.cheapest_reaching(table.configs, e)) for e in chosen]


def _section(study, out_dir, skipped, docs):
    name = study.name
    sub = os.path.join(docs, "tradeoffs")
    os.makedirs(sub, exist_ok=True)
    for f in ("runs.csv", "pareto.png", "convergence.png"):
        src = os.path.join(out_dir, f)
        if os.path.exists(src):
            shutil.copyfile(src, os.path.join(sub, "%s_%s" % (name, f)))
    text = open(os.path.join(out_dir, "report.md")).read()
    body = text.split("\n", 1)[1]
    body = body.replace("](pareto.png)", "](tradeoffs/%s_pareto.png)" % name)
    body = body.replace("](convergence.png)", "](tradeoffs/%s_convergence.png)" % name)
    body = body.replace("\n## ", "\n### ")
    out = ["## %s" % study.title, "", "Study `%s`; runs: [`tradeoffs/%s_runs.csv`](tradeoffs/%s_runs.csv)."
           % (name, name, name)]
    if skipped:
        out += ["", "**Incomplete:** %d runs of this study were not run within the budget." % skipped]
    return out + [body.strip(), ""]


def write(done, docs, command):
    lines = ["# The speed–accuracy map", "",
             "Written by `%s` from the study files in `studies/` (the tool: `docs/studies.md`). Every "
             "figure below is a run of the cache; its row in the study's `runs.csv` (linked) has the exact "
             "command, commit, CPU and date. Costs are CPU seconds of one rank unless a study says otherwise; "
             "they are this machine's and compare only within a study. What the map says, with its numbers: "
             "[results.md](results.md#the-speedaccuracy-map). The last section, *What to pick*, sums it up." % command,
             ""]
    pick = ["## What to pick", "",
            "Per scene, the cheapest measured run reaching a loose, a middle and a tight target error "
            "(the study's targets; `run` is its key in that study's runs.csv).", "",
            "| scene | error | low accuracy | medium | high accuracy |", "|---|---|---|---|---|"]
    sections = []
    for study, table, out_dir, skipped in done:
        sections += _section(study, out_dir, skipped, docs)
        cells = []
        for eps, c in _pick(table):
            cells.append("ε %s: none" % report.g(eps) if c is None else
                         "ε %s: %s (%s %s; run %s)" % (report.g(eps), report.config_name(table, c),
                                                       report.g(c["cost"]), report.COST_LABEL[study.cost],
                                                       c["runs"][0]))
        if cells:
            pick.append("| %s | %s | %s |" % (study.title, study.error, " | ".join(cells)))
    text = "\n".join(lines + sections + pick).rstrip() + "\n"
    path = os.path.join(docs, "tradeoffs.md")
    with open(path, "w") as f:
        f.write(text)
    return path
