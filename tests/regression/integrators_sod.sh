#!/usr/bin/env bash
# Issue 5, acceptance 2: Sod 3-D (foundation setup, R = 16: 1,152 particles) with every integrator
# family — kdk, rk4, ssp, ARKODE ERK (adaptive), ARKODE implicit (SDIRK + SNES), CVODE BDF (+ SNES) — on
# 1 and 2 ranks: L1_density within 10% of kdk's (on 1 rank), and the summary records the integrator's
# cost. Measured on 1 rank (deterministic: the same bits on every CPU and path), ratio to kdk's 0.03103:
# rk4 0.984, ssp 0.989, ARKODE ERK 0.984, DIRK 0.983, CVODE 0.983 (R = 24: 0.981-0.989; R = 64, the
# README's table: 0.984-0.996): the shock tube's error is spatial at every resolution, and R = 16 costs
# a tenth of R = 32 (ARKODE DIRK 5 s instead of 65 s).
# `integrators_sod.sh 1` runs them on 1 rank (two lanes: the implicit ARKODE run, the longest, beside
# the other five) and CVODE on the sound wave (below); `integrators_sod.sh 2` on 2 ranks, one at a
# time. Two ctest tests, so that the 1-rank half shares the machine with other 1-core tests.
# Spread (scripts/threshold_spread; docs/spread.md): the test's own initial state | the same displaced by
# up to 1e-6 of the spacing, seeds 1, 2, 3. Every run is the same bits on every CPU and -sph_simd path
# (simd_paths.sh), so these realisations (and 1 vs 2 ranks where compared) are the whole spread.
#   L1 ratios to kdk identical to four digits in every run (rk4 0.984, ssp 0.989, ERK 0.984, DIRK 0.983,
#   CVODE 0.983; bound 0.9-1.1), 1 and 2 ranks alike. CVODE/kdk on the sound wave, 0.930 on the lattice
#   (0.9-1.1), is a lattice claim: jittered, the error is the particle noise's (4-5x the lattice's), which
#   CVODE's steps damp more than kdk's: 0.860 0.739 0.739 (it was 0.970 1.043 0.917 with the reversed
#   H prediction), so the jittered runs fail its lower bound.
source "$(dirname "$0")/common.sh"
ranks=${1:?usage: integrators_sod.sh 1|2}
base=(-options_file "$ROOT/options/sod3d.opts" -scene_resolution 16)
declare -A opts=(
  [kdk]="-ts_type kdk"
  [rk4]="-ts_type rk -ts_rk_type 4"
  [ssp]="-ts_type ssp"
  [arkode_erk]="-integrator arkode -arkode_rtol 1e-3 -arkode_atol 1e-4"
  [arkode_dirk]="-integrator arkode -arkode_method dirk -arkode_rtol 1e-3 -arkode_atol 1e-4"
  [cvode_bdf]="-integrator cvode -cvode_method bdf -cvode_rtol 1e-3 -cvode_atol 1e-4"
)
one() { # shellcheck disable=SC2086
  quiet "$SPH" "${base[@]}" ${opts[$1]} -output_dir "$W/${1}_1"; }
if [ "$ranks" = 1 ]; then
  one arkode_dirk &
  for name in kdk rk4 ssp arkode_erk cvode_bdf; do one "$name"; done
  wait_all
else
  one kdk # the reference
  for name in kdk rk4 ssp arkode_erk arkode_dirk cvode_bdf; do
    # shellcheck disable=SC2086
    quiet mpirun_n 2 "$SPH" "${base[@]}" ${opts[$name]} -output_dir "$W/${name}_2"
  done
fi
/usr/bin/python3 - "$W" "$ranks" <<'PY'
import json, sys
w, p = sys.argv[1], int(sys.argv[2])
ref = json.load(open(w + "/kdk_1/summary.json"))["errors"]["L1_density"]
bad = []
for name in ["kdk", "rk4", "ssp", "arkode_erk", "arkode_dirk", "cvode_bdf"]:
    s = json.load(open("%s/%s_%d/summary.json" % (w, name, p)))
    l1, it = s["errors"]["L1_density"], s["integrator"]
    if s["ranks"] != p:
        bad.append("%s: ran on %d ranks, not %d" % (name, s["ranks"], p))
    for key in ("steps", "rhs_evaluations", "wall_seconds"):
        if key not in it:
            bad.append("%s_%d: summary integrator lacks %s" % (name, p, key))
    print("%-12s P=%d L1 %.5f (kdk 1 rank %.5f, ratio %.3f) steps %d rhs %d nonlinear %s linear %s %.1f s" % (
        name, p, l1, ref, l1 / ref, it["steps"], it["rhs_evaluations"], it.get("nonlinear_iterations", 0),
        it.get("linear_iterations", 0), it["wall_seconds"]))
    if not abs(l1 / ref - 1) <= 0.10:
        bad.append("%s on %d ranks: L1_density %.5f not within 10%% of kdk's %.5f" % (name, p, l1, ref))
if bad:
    sys.exit("FAIL: " + "; ".join(bad))
PY
[ "$ranks" = 1 ] || exit 0
# The implicit solves on a right-hand side with a noise floor: the 1-D sound wave converges H to 1e-10,
# which PETSc's residual-reduction test alone (1e-8) cannot see met; with the integrator's own weighted
# test CVODE BDF (default tolerances) runs and its L1_velocity is within 10% of kdk's (1.24e-7 vs 1.28e-7).
quiet "$SPH" -options_file "$ROOT/options/sound1d.opts" -output_dir "$W/sound_kdk"
quiet "$SPH" -options_file "$ROOT/options/sound1d.opts" -integrator cvode -output_dir "$W/sound_cvode"
$CHECK vs errors.L1_velocity "$W/sound_cvode" '<=' 1.1 "$W/sound_kdk"
$CHECK vs errors.L1_velocity "$W/sound_cvode" '>=' 0.9 "$W/sound_kdk"
