"""Runs a study's runs through a cache: one directory per run, keyed by its options and the binary.

OUT/cache/KEY/ holds the run's outputs (summary.json, timeseries.csv, stdout and stderr; snapshots are
deleted once the run is done unless asked to keep them) and result.json: the options, the exact
command, the binary's git hash, CPU, date and every timing repeat (wall, child CPU from getrusage, peak
resident memory). The metrics are evaluated from summary.json when the report is written, so a study
file's metrics can change without a run. A run whose result.json exists is not run again; one interrupted
before writing it is run again from scratch, so an interrupted study resumes where it stopped.
A run that fails (non-zero exit, or killed at --timeout) is cached too, with its last error line:
the study reports it rather than retrying it on every call.
"""
import datetime
import hashlib
import json
import os
import shlex
import shutil
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor

from . import glass


MPIEXEC = ["mpiexec", "--allow-run-as-root", "--oversubscribe"]


def cpu_info():
    """Model name, family/model and the SIMD flags that select a code path, from /proc/cpuinfo."""
    info = {"model": "unknown", "family": "", "model_number": "", "flags": ""}
    try:
        with open("/proc/cpuinfo") as f:
            text = f.read().split("\n\n")[0]
    except OSError:
        return info
    fields = dict(line.split(":", 1) for line in text.splitlines() if ":" in line)
    fields = {k.strip(): v.strip() for k, v in fields.items()}
    flags = set(fields.get("flags", "").split())
    info.update(model=fields.get("model name", "unknown"), family=fields.get("cpu family", ""),
                model_number=fields.get("model", ""),
                flags=" ".join(f for f in ("avx2", "fma", "avx512f", "avx512vl", "avx512bw") if f in flags))
    return info


def binary_id(sph, root):
    """The binary's git hash (from `sph -version`). A binary built in this checkout (under ROOT) whose
    sources have uncommitted changes is not named by that hash, so its SHA-256 is appended; a binary
    elsewhere (a frozen copy for a long study) is named by its hash alone."""
    try:
        out = subprocess.run([sph, "-version"], capture_output=True, text=True, timeout=60).stdout
    except (OSError, subprocess.TimeoutExpired) as e:
        raise SystemExit("study: cannot run the binary %s: %s" % (sph, e))
    line = next((l for l in out.splitlines() if l.startswith("sph ")), None)
    if line is None or "(" not in line:
        raise SystemExit("study: %s -version did not print its version line" % sph)
    git = line.split("(", 1)[1].split(")", 1)[0]
    inside = os.path.realpath(sph).startswith(os.path.realpath(root) + os.sep)
    dirty = inside and subprocess.run(["git", "-C", root, "status", "--porcelain", "--", "src", "include",
                                       "CMakeLists.txt"], capture_output=True, text=True).stdout.strip()
    if dirty:
        with open(sph, "rb") as f:
            git += "+" + hashlib.sha256(f.read()).hexdigest()[:12]
    return git, line


class Runner:
    def __init__(self, sph, out, root, ranks=1, jobs=1, repeat=1, budget_min=None, timeout=1800,
                 keep_snapshots=False, log=sys.stdout):
        self.sph, self.out, self.root = os.path.abspath(sph), out, root
        self.ranks, self.jobs, self.repeat = ranks, jobs, repeat
        self.budget = budget_min * 60 if budget_min else None
        self.timeout, self.keep, self.log = timeout, keep_snapshots, log
        self.binary, self.version = binary_id(self.sph, root)
        self.cpu = cpu_info()
        self.started = time.monotonic()
        self.executed = self.skipped = 0
        self.lock = threading.Lock()
        self.glass_lock = threading.Lock()  # one glass tile made at a time

    def dir_of(self, run):
        return os.path.join(self.out, run.key(self.binary))

    def cached(self, run):
        path = os.path.join(self.dir_of(run), "result.json")
        if not os.path.exists(path):
            return None
        with open(path) as f:
            return json.load(f)

    def command(self, run, out_dir):
        args = glass.resolve(run.args(), self.sph, self.root, self.ranks, self.glass_lock)
        cmd = [self.sph] + args + ["-output_dir", out_dir, "-progress_interval", "1e30"]
        return (MPIEXEC + ["-n", str(self.ranks)] + cmd) if self.ranks > 1 else cmd

    def _launch(self, cmd, out_dir):
        """Runs cmd, returns (exit code or 'timeout', wall s, child CPU s, peak RSS MiB)."""
        os.makedirs(out_dir, exist_ok=True)
        env = dict(os.environ, OMPI_MCA_pml="ob1", OMPI_MCA_btl="self,vader")
        with open(os.path.join(out_dir, "stdout.txt"), "w") as so, \
                open(os.path.join(out_dir, "stderr.txt"), "w") as se:
            t0 = time.monotonic()
            p = subprocess.Popen(cmd, stdout=so, stderr=se, env=env, start_new_session=True)
            killed = []
            timer = threading.Timer(self.timeout, lambda: (killed.append(1), kill_group(p))) if self.timeout else None
            if timer:
                timer.start()
            _, status, ru = os.wait4(p.pid, 0)
            wall = time.monotonic() - t0
            if timer:
                timer.cancel()
            p.returncode = os.waitstatus_to_exitcode(status)
        code = "timeout" if killed else p.returncode
        return code, wall, ru.ru_utime + ru.ru_stime, ru.ru_maxrss / 1024.0

    def _over_budget(self):
        return self.budget is not None and time.monotonic() - self.started > self.budget

    def usable(self, run):
        """The cached result, or None where it must run again (not run, or killed at a shorter --timeout
        than this call's)."""
        res = self.cached(run)
        if res is not None and res["status"] == "timeout" and res.get("timeout_s", 0) < (self.timeout or 1e30):
            return None
        return res

    def _done(self, res):
        """Whether a usable result is all this call wants of the run (a failure, or every timing repeat)."""
        return res is not None and (res["status"] != "ok" or len(res["timings"]) >= self.repeat)

    def complete(self, run):
        return self._done(self.usable(run))

    def execute(self, run, study):
        """Runs what the cache lacks of one run (all of it, or the missing timing repeats)."""
        res = self.usable(run)
        if self._done(res):
            return res
        if self._over_budget():
            with self.lock:
                self.skipped += 1
            return None
        d = self.dir_of(run)
        if res is None:
            shutil.rmtree(d, ignore_errors=True)
            res = self._first(run, study, d)
        while res["status"] == "ok" and len(res["timings"]) < self.repeat:
            rd = os.path.join(d, "repeat")
            shutil.rmtree(rd, ignore_errors=True)
            code, wall, cpu, rss = self._launch(self.command(run, rd), rd)
            shutil.rmtree(rd, ignore_errors=True)
            if code != 0:
                break
            res["timings"].append({"wall": wall, "cpu": cpu, "rss_mib": rss})
        self._write(d, res)
        with self.lock:
            self.executed += 1
            label = getattr(run, "label", None) or study.differs(run.point) + _res_label(study, run)
            self.log.write("study: %-40s %s\n" % (label, _status_line(res)))
            self.log.flush()
        return res

    def _first(self, run, study, d):
        try:
            cmd = self.command(run, d)
        except glass.GlassError as e:
            cmd, glass_error = [self.sph] + run.args(), str(e)
            os.makedirs(d, exist_ok=True)
        else:
            glass_error = None
        code, wall, cpu, rss = self._launch(cmd, d) if glass_error is None else ("glass", 0.0, 0.0, 0.0)
        res = {"key": run.key(self.binary), "point": run.point, "realisation": run.realisation,
               "options": run.options, "command": " ".join(shlex.quote(c) for c in cmd),
               "binary": self.binary, "version": self.version, "cpu": self.cpu, "ranks": self.ranks,
               "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
               "load_average": os.getloadavg()[0], "timings": [], "status": "ok"}
        if code != 0:
            res["status"] = "timeout" if code == "timeout" else "exit %s" % code
            res["timeout_s"] = self.timeout
            res["message"] = glass_error or _last_error(d)
            return res
        with open(os.path.join(d, "summary.json")) as f:
            summary = json.load(f)
        res["timings"].append({"wall": wall, "cpu": cpu, "rss_mib": rss})
        res["counts"] = {"n_particles": summary.get("n_particles"), "steps": summary.get("steps"),
                         "rhs_evaluations": summary.get("rhs_evaluations"),
                         "particle_updates": _updates(summary), "wall_in_code": summary.get("wall_seconds")}
        if not self.keep:
            for f in os.listdir(d):
                if f.startswith("snapshot") and (f.endswith(".h5") or f.endswith(".xmf")):
                    os.remove(os.path.join(d, f))
        return res

    @staticmethod
    def _write(d, res):
        tmp = os.path.join(d, "result.json.tmp")
        with open(tmp, "w") as f:
            json.dump(res, f, indent=1, sort_keys=True)
        os.replace(tmp, os.path.join(d, "result.json"))  # a result exists whole or not at all

    def execute_all(self, runs, study, priority=None):
        """Every run, `jobs` at a time, started in descending priority (the first of equals first: the
        longest first packs the jobs best); results in the order of runs (None where the budget ran
        out), each with its summary.json attached as res["summary"]."""
        order = sorted(range(len(runs)), key=lambda i: -priority(runs[i])) if priority else range(len(runs))
        results = [None] * len(runs)
        with ThreadPoolExecutor(max_workers=max(1, self.jobs)) as pool:
            for i, res in zip(order, pool.map(lambda i: self.execute(runs[i], study), order)):
                results[i] = res
        for run, res in zip(runs, results):
            if res is not None and res["status"] == "ok":
                with open(os.path.join(self.dir_of(run), "summary.json")) as f:
                    res["summary"] = json.load(f)
        return results


def kill_group(p):
    """Kills a run started with start_new_session=True and everything it started (mpiexec's ranks)."""
    try:
        os.killpg(p.pid, 9)
    except OSError:
        pass


def _updates(summary):
    n, steps = summary.get("n_particles"), summary.get("steps")
    real = summary.get("particle_updates")  # individual time steps report the real number
    return real if isinstance(real, (int, float)) else (n * steps if n and steps else None)


def _last_error(d):
    for name in ("stderr.txt", "stdout.txt"):
        try:
            with open(os.path.join(d, name)) as f:
                lines = [l.strip() for l in f if l.strip()]
        except OSError:
            continue
        for l in reversed(lines):
            if "rror" in l or "stop" in l or "fail" in l.lower():
                return l[:300]
        if lines:
            return lines[-1][:300]
    return ""


def _res_label(study, run):
    parts = []
    if study.resolution:
        parts.append("%s %s" % (study.resolution, run.point[study.resolution]))
    if run.realisation:
        parts.append("seed %d" % run.realisation)
    return (" [" + ", ".join(parts) + "]") if parts else ""


def _status_line(res):
    if res["status"] != "ok":
        return "%s: %s" % (res["status"], res.get("message", ""))
    t = res["timings"]
    return "cpu %.2f s (x%d)" % (min(x["cpu"] for x in t), len(t))
