#!/usr/bin/env bash
# Issue 31, acceptance 1-2: the quick table of the extremes suite (scripts/extremes --quick: 28 cases,
# about 35 s one at a time on a Zen 5 core). Each case asserts its verdict: runs correctly (its bounds are
# in python/extremes/cases.py, where the physics claim is), stops cleanly naming the cause, or shows the
# documented limit; never NaN output, a hang (each case has a wall bound), a signal or an unexplained exit.
# The measured values and their spread (none for the deterministic runs: the same bits on every CPU and
# SIMD path, simd_paths.sh; 1 against 4 ranks differs by 8e-14 relative, bound 1e-10) are in docs/extremes.md.
# One case is checked here besides: a case whose stop no longer names its cause must fail the suite
# (the verdict can fail), by asking the NaN case for a cause it does not print.
source "$(dirname "$0")/common.sh"
"$ROOT/scripts/extremes" --quick --jobs 1 --sph "$SPH" --out "$W/x" | tee "$W/quick.txt"
grep -q "^extremes: 28 cases, 0 fail" "$W/quick.txt" || { echo "FAIL: the quick table did not pass"; exit 1; }
test -s "$W/x/extremes.md" || { echo "FAIL: no report"; exit 1; }
# The verdict can fail: the same NaN run, expected to name another step.
/usr/bin/python3 - "$ROOT" "$SPH" "$W/y" <<'PY'
import sys
sys.path.insert(0, sys.argv[1] + "/python")
from extremes import cases, suite
case = [c for c in cases.all_cases() if c.name == "nan_step5"][0]
case.cause = r"\(step 6\)"
res = suite.run([case], sys.argv[2], sys.argv[3], 1, print)
sys.exit(0 if res["nan_step5"]["verdict"] == "FAIL" else "FAIL: a wrong cause passed")
PY
echo "extremes: ok"
