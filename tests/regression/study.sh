#!/usr/bin/env bash
# Issue 30, acceptance 2 and 5: the trade-study tool end to end, on the quick variants of the Sod 3-D
# and square studies (about 30 s of runs, one at a time).
# 1. The cache: a second call runs nothing ("0 runs") and writes the same report.md byte for byte;
#    one more resolution in the study file runs exactly the two new configurations (the kernels
#    design varies resolution x {m4, c4}).
# 2. Physics the numbers must show (every run below is the same bits on every CPU and -sph_simd path,
#    simd_paths.sh, so the errors have no spread; the costs are CPU times, whose spread is the machine's):
#    - Sod 3-D, R = 16: every integrator (rk4, ssp, ARKODE ERK and DIRK, CVODE BDF) lands within 5% of
#      kdk's L1 density (measured ratios 0.983-0.989: the error is spatial), and kdk is the cheapest, in
#      RHS evaluations and in CPU seconds (measured: the next cheapest, rk4, 1.72x kdk's CPU, idle and in a
#      clean-clone suite run alike; CPU ratios move by up to 1.4x under load, see below).
#    - The square, R = 24 and 48: DISPH dominates SSPH. No SSPH run is on the front of error against
#      particle updates; at each R DISPH's error is below half of SSPH's (measured 0.14 and 0.23) at no
#      more particle updates (measured 0.90x and 0.91x: DISPH takes fewer steps); and DISPH at R = 24
#      beats SSPH at R = 48 in error and in CPU seconds (0.0073 vs 0.030; 0.43 s vs 2.4 s). Equal cost
#      is asserted in particle updates, not CPU seconds: under the suite's two lanes a run's CPU time
#      moves by up to 1.4x (DISPH/SSPH at R = 48: 0.93 idle, 1.32 in a clean-clone suite run).
source "$(dirname "$0")/common.sh"
study() { "$ROOT/scripts/study" "$@" --quick --jobs 1 --sph "$SPH" --out "$W/s"; }
study "$ROOT/studies/sod3d.yaml" > "$W/first.txt"
cat "$W/first.txt"
cp "$W/s/sod3d-quick/report.md" "$W/report1.md"
study "$ROOT/studies/sod3d.yaml" | tee "$W/second.txt"
grep -q "^study sod3d: 0 runs," "$W/second.txt" || { echo "FAIL: the second call ran something"; exit 1; }
cmp "$W/report1.md" "$W/s/sod3d-quick/report.md" || { echo "FAIL: report.md changed on the second call"; exit 1; }
sed 's/axes: {scene_resolution: \[12, 16, 24\]}/axes: {scene_resolution: [12, 16, 20, 24]}/' \
  "$ROOT/studies/sod3d.yaml" > "$W/sod3d_plus.yaml"
grep -q '12, 16, 20, 24' "$W/sod3d_plus.yaml" || { echo "FAIL: could not add a value to the study file"; exit 1; }
study "$W/sod3d_plus.yaml" | tee "$W/third.txt"
grep -q "^study sod3d: 2 runs to do," "$W/third.txt" || { echo "FAIL: a new axis value did not run exactly 2 runs"; exit 1; }
grep -q "^study sod3d: 2 runs," "$W/third.txt" || { echo "FAIL: the new axis value's runs did not all run"; exit 1; }
study "$ROOT/studies/square.yaml" > /dev/null
ROOT="$ROOT" /usr/bin/python3 - "$W/s" <<'PY'
import csv, os, sys
out = sys.argv[1]
sys.path.insert(0, os.path.join(os.environ["ROOT"], "python"))
from sphstudy import analysis
bad = []
sod = [r for r in csv.DictReader(open(out + "/sod3d-quick/runs.csv")) if r["status"] == "ok"]
at16 = {r["integrator"]: r for r in sod if r["scene_resolution"] == "16" and r["kernel"] == "m4"
        and r["switch"] == "balsara"}
kdk = at16["kdk"]
for name in ("rk4", "ssp", "arkode_erk", "arkode_dirk", "cvode_bdf"):
    r = at16[name]
    ratio = float(r["L1_density"]) / float(kdk["L1_density"])
    cpu = float(r["cpu_seconds"]) / float(kdk["cpu_seconds"])
    rhs = int(r["rhs_evaluations"]) / int(kdk["rhs_evaluations"])
    print("sod3d R=16 %-11s L1/kdk %.4f  CPU/kdk %.2f  RHS/kdk %.2f" % (name, ratio, cpu, rhs))
    if abs(ratio - 1) > 0.05:
        bad.append("%s: L1_density %.4f of kdk's, not within 5%%" % (name, ratio))
    if cpu <= 1 or rhs <= 1:
        bad.append("%s is as cheap as kdk (CPU %.2fx, RHS %.2fx)" % (name, cpu, rhs))
sq = [r for r in csv.DictReader(open(out + "/square-quick/runs.csv")) if r["status"] == "ok"]
by = {(r["formulation"], r["scene_resolution"]): r for r in sq}
front = analysis.pareto_front([float(r["particle_updates"]) for r in sq], [float(r["mean_dP_over_P"]) for r in sq])
on = [sq[i]["formulation"] + " R " + sq[i]["scene_resolution"] for i in front]
print("square front (error against particle updates):", ", ".join(on))
if any(sq[i]["formulation"] == "ssph" for i in front):
    bad.append("an SSPH run is on the square's front: %s" % on)
for res in ("24", "48"):
    d, s = by[("disph", res)], by[("ssph", res)]
    er = float(d["mean_dP_over_P"]) / float(s["mean_dP_over_P"])
    ur = float(d["particle_updates"]) / float(s["particle_updates"])
    cr = float(d["cpu_seconds"]) / float(s["cpu_seconds"])
    print("square R=%s DISPH/SSPH error %.3f particle updates %.3f (CPU %.3f, not asserted)" % (res, er, ur, cr))
    if er >= 0.5 or ur > 1.0:
        bad.append("square R=%s: DISPH/SSPH error %.3f (< 0.5), particle updates %.3f (<= 1)" % (res, er, ur))
d, s = by[("disph", "24")], by[("ssph", "48")]
if not (float(d["mean_dP_over_P"]) < float(s["mean_dP_over_P"]) and float(d["cpu_seconds"]) < float(s["cpu_seconds"])):
    bad.append("DISPH at R=24 does not beat SSPH at R=48 in both error and CPU")
if bad:
    sys.exit("FAIL: " + "; ".join(bad))
print("study: ok")
PY
