"""Runs the extremes table (cases.py) and gives every case its verdict: the measured outcome (outcome.py,
with the checks of checks.py applied) against the expected one."""
import json
import os
import re
import threading
from concurrent.futures import ThreadPoolExecutor

from . import checks, outcome

PROBES = {"pairs": checks.probe_pairs, "timeseries": checks.probe_timeseries, "sine": checks.probe_sine}


def select(cases, quick, only):
    chosen = [c for c in cases if (c.quick or not quick) and (not only or re.search(only, c.name))]
    names = {c.name for c in chosen}
    by_name = {c.name: c for c in cases}
    for c in list(chosen):  # the reference runs a chosen case compares with
        for r in c.refs():
            if r not in names:
                chosen.insert(0, by_name[r])
                names.add(r)
    return chosen


def measure(case, sph, out, done):
    """Runs the case (after its references) and applies probes and checks; returns the result dict."""
    if case.prepare:
        case.args = case.args + case.prepare(out)
        case.prepare = None
    res = outcome.run_case(case, sph, out)
    outdir = os.path.join(out, case.name)
    if res["outcome"] == "ran":
        try:
            for probe in case.probes:
                if probe[0] == "compare":
                    res["metrics"].update(checks.probe_compare(outdir, os.path.join(out, probe[1])))
                else:
                    res["metrics"].update(PROBES[probe[0]](outdir))
        except (OSError, KeyError, ValueError) as e:
            res["outcome"], res["cause"] = "broken", "probe failed: %s" % e
    if res["outcome"] == "ran":
        refs = {r: done[r]["metrics"] for r in case.refs() if r in done}
        refs[case.name] = res["metrics"]  # a scan's first point is its own reference
        res["checks"] = []
        ok_all = True
        for c in case.checks:
            ok, text = c.evaluate(res["metrics"], refs)
            res["checks"].append({"check": c.text(), "ok": ok, "measured": text})
            ok_all = ok_all and ok
        res["outcome"] = "correct" if ok_all else "wrong"
        res["shown"] = {m: res["metrics"][m] for m in case.show if m in res["metrics"]}
    res["verdict"] = verdict(case, res)
    return res


def verdict(case, res):
    """pass when the measured outcome is one the case allows (a 'limit' is a documented wrong answer),
    and a stop names the expected cause."""
    allowed = {"limit": "wrong"}
    expect = {allowed.get(e, e) for e in case.expect.split("|")}
    if res["outcome"] not in expect:
        return "FAIL"
    if res["outcome"] == "stopped" and case.cause and not re.search(case.cause, res["cause"]):
        return "FAIL"
    return "pass"


def run(cases, sph, out, jobs, log):
    """Reference runs first, then the rest, `jobs` at a time (multi-rank runs alone, after them)."""
    done, lock = {}, threading.Lock()
    refs = {r for c in cases for r in c.refs()}
    waves = [[c for c in cases if c.name in refs], [c for c in cases if c.name not in refs]]

    def one(case):
        res = measure(case, sph, out, done)
        with lock:
            done[case.name] = res
            log("%-28s %-8s %-7s %6.1f s  %s" % (case.name, res["outcome"], res["verdict"], res["wall"] or 0,
                                                 res["cause"] or "; ".join(c["measured"] for c in res.get("checks", []))))
        return res

    for wave in waves:
        serial = [c for c in wave if c.ranks > 1]
        with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
            list(pool.map(one, [c for c in wave if c.ranks == 1]))
        for c in serial:
            one(c)
    with open(os.path.join(out, "results.json"), "w") as f:
        json.dump(done, f, indent=1, sort_keys=True)
    return done
