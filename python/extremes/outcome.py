"""One case of the extremes suite: run it with a wall-clock bound and classify what happened.

Outcomes (measured, never assumed):
  correct  exit 0, every output finite, every check within its bound;
  wrong    exit 0 and finite, but a check out of its bound (an exit 0 with a wrong answer);
  stopped  non-zero exit with one line naming the cause ("sph: error: ..."), nothing half-written
           (every HDF5 file in the output opens; a failure in the run leaves failure.h5);
  broken   anything else: a hang (killed at the case's wall bound), a signal, a non-zero exit without
           a one-line cause, non-finite numbers in an output, an unreadable file.
"""
import json
import math
import os
import re
import shutil
import subprocess
import time

from sphstudy.runner import MPIEXEC, kill_group

ENV = dict(os.environ, OMPI_MCA_pml="ob1", OMPI_MCA_btl="self,vader")


def _finite_tree(x):
    if isinstance(x, float):
        return math.isfinite(x)
    if isinstance(x, dict):
        return all(_finite_tree(v) for v in x.values())
    if isinstance(x, list):
        return all(_finite_tree(v) for v in x)
    return True


def _h5_problem(outdir):
    """The first HDF5 file of the run that does not open or holds a non-finite particle field."""
    import h5py
    import numpy as np
    for name in sorted(os.listdir(outdir)):
        if not name.endswith(".h5"):
            continue
        path = os.path.join(outdir, name)
        try:
            with h5py.File(path, "r") as f:
                if name == "failure.h5" or "PartType0" not in f:
                    continue  # a diagnostic snapshot holds the bad state on purpose
                for key, ds in f["PartType0"].items():
                    if ds.dtype.kind == "f" and not np.all(np.isfinite(ds[()])):
                        return "%s: %s is not finite" % (name, key)
        except OSError as e:
            return "%s does not open (%s)" % (name, str(e).split("\n")[0])
    return None


def flatten(summary, prefix=""):
    """summary.json as {"errors.L1_density": x, "conservation.energy_rel_drift": y, "steps": n, ...}."""
    out = {}
    for k, v in summary.items():
        key = prefix + k
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            out[key] = float(v)
    return out


def run_case(case, sph, out):
    """Runs case (cases.Case) into out/NAME; returns the raw result (no verdict)."""
    outdir = os.path.join(out, case.name)
    shutil.rmtree(outdir, ignore_errors=True)
    os.makedirs(out, exist_ok=True)
    cmd = ([*MPIEXEC, "-n", str(case.ranks)] if case.ranks > 1 else []) + [sph, *case.args, "-output_dir", outdir]
    t0 = time.time()
    res = {"name": case.name, "command": " ".join(cmd), "rc": None, "wall": None, "cause": "", "metrics": {}}
    # A session of its own, so that a hang is killed with every rank mpiexec started.
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV,
                         start_new_session=True)
    try:
        _, stderr = p.communicate(timeout=case.wall)
    except subprocess.TimeoutExpired:
        kill_group(p)
        _, stderr = p.communicate()
        res["wall"] = time.time() - t0
        res["outcome"], res["cause"] = "broken", "hang: killed after the %g s wall bound" % case.wall
        res["stderr_tail"] = (stderr or "")[-2000:]
        return res
    res["rc"] = p.returncode
    res["wall"] = time.time() - t0
    errors = [l for l in stderr.splitlines() if l.startswith("sph: error:")]
    res["stderr_tail"] = stderr[-2000:]
    if os.path.isdir(outdir):
        problem = _h5_problem(outdir)
    else:
        problem = None
    if p.returncode != 0:
        if p.returncode < 0 or p.returncode > 128:
            res["outcome"], res["cause"] = "broken", "signal or abort (exit %d)" % p.returncode
        elif len(errors) < 1:
            res["outcome"], res["cause"] = "broken", "exit %d without a one-line cause" % p.returncode
        elif problem:
            res["outcome"], res["cause"] = "broken", "half-written output: " + problem
        else:
            res["outcome"], res["cause"] = "stopped", errors[0][len("sph: error: "):]
        return res
    summary_path = os.path.join(outdir, "summary.json")
    try:
        with open(summary_path) as f:
            text = f.read()
        summary = json.loads(text)
    except (OSError, ValueError) as e:
        res["outcome"], res["cause"] = "broken", "exit 0 without a readable summary.json (%s)" % e
        return res
    if re.search(r"\bnan\b|\binf\b", text, re.IGNORECASE) or not _finite_tree(summary) or problem:
        res["outcome"], res["cause"] = "broken", problem or "summary.json holds a non-finite number"
        return res
    res["metrics"] = flatten(summary)
    res["outcome"] = "ran"  # correct or wrong once the checks are applied
    return res
