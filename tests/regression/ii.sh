#!/usr/bin/env bash
# Imaeda-Inutsuka velocity separation (issue 6): the solver on the 2-D sinusoidal shear.
# - acceptance 2: Wendland C4, lambda = 1e-2, level 0, 128^2: every solve reaches -ii_ksp_rtol 1e-8
#   (true residual) within 100 Krylov iterations per component with the best preconditioner; the
#   table for each preconditioner is printed;
# - acceptance 3: two initial guesses give V within 10x the tolerance (Wendland C4, and M4 measured),
#   on the Gresho vortex at t = 0;
# - acceptance 4: V after 10 steps agrees on 1 and 2 ranks to 1e-8 relative;
# - level 1 converges to 1e-8 relative in <= 10 Newton iterations per step (shear 128^2);
# - the per-step solver record (ii_solver.csv) and the summary totals are written;
# - the thermal-equation choice (-ii_thermal fluid|particle): each conserves its own invariant;
# - the hydrodynamics with the scheme still conserves energy on Sod (kdk, 3-D, R = 16).
# - Sod 1-D on three ranks (migrations not on every rank at once) gives the 1-rank particles.
# Spread (scripts/threshold_spread; docs/spread.md): the test's own initial state | the same displaced by
# up to 1e-6 of the spacing, seeds 1, 2, 3. Every run is the same bits on every CPU and -sph_simd path
# (simd_paths.sh), so these realisations (and 1 vs 2 ranks where compared) are the whole spread.
#   solver table (128^2): chebyshev 1.6 | 7.8 iterations, icc 2.4 | 2.5, gamg 11.3 | 13.7 (<= 100); the
#   best preconditioner reaching the tolerance is icc in every run (residual 1.5e-9 to 1.8e-9, <= 1e-8); on
#   the jittered states the unassembled solves stop at a true residual of 1.17e-8 to 1.21e-8 (their Krylov
#   test is on another norm) and are printed as not reaching it; uniqueness 3.8e-10 in every run (C4,
#   <= 1e-9; M4, reported: 4.7e-10 to 4.9e-10); 1 vs 2 ranks 6.5e-14 | 2.1e-13 to 2.3e-13 (1e-8); level 1:
#   2 Newton iterations in every run (<= 10), residual 4.9e-13 | 5.2e-9 to 5.3e-9 (<= 1e-8); thermal: fluid
#   energy 9.9e-16 | 1.3e-14 to 1.5e-14 (<= 1e-12), particle entropy 6.0e-13 | 5.4e-13 to 5.5e-13
#   (<= 1e-10); sigma_V 1.63 | 1.59 to 1.63 (>= 1) and 0.037 (<= 0.1); Sod energy 6.6e-5 (1e-3);
#   Sod L1 ratio comp/none 1.022 in every run (<= 1.1). The sound-wave ratio, 1.037 on the lattice
#   (<= 1.1), is a lattice claim: at 1e-6 jitter the particle noise is 2.5x the wave's own error and the
#   scheme acts on it (1.026 1.106 1.113).
source "$(dirname "$0")/common.sh"
SH="-options_file $ROOT/options/shear.opts -velocity_separation ii -ii_lambda 1e-2"
# The longest run (Sod 3-D with the scheme, checked below) goes beside the others from the start.
quiet "$SPH" -options_file "$ROOT/options/sod3d.opts" -scene_resolution 32 -velocity_separation ii \
  -ii_lambda_mode compression -output_dir "$W/sod_comp" &
sod_comp=$!
best=1000000
printf "%-44s %10s %12s %10s\n" "preconditioner (128^2, 20 steps)" "its/solve" "max rel res" "s/solve"
pcs=("-ii_pc_type none" "-ii_pc_type jacobi" "-ii_preconditioner neumann" "-ii_preconditioner chebyshev"
     "-ii_operator assembled -ii_pc_type icc" "-ii_operator assembled -ii_pc_type gamg")
lane() { # the runs k, k + 2, k + 4 one after another (two lanes; the test holds two cores)
  local k
  for ((k = $1; k < ${#pcs[@]}; k += 2)); do
    # shellcheck disable=SC2086
    quiet "$SPH" $SH -scene_resolution 128 -ts_max_steps 20 -ii_initial_guess zero -ii_ksp_rtol 1e-8 ${pcs[$k]} \
      -output_dir "$W/pc$k"
  done
}
lane 0 &
l0=$!
lane 1 &
wait_for $l0 $!
for k in "${!pcs[@]}"; do
  pc=${pcs[$k]}
  line=$(/usr/bin/python3 - "$W/pc$k" "$pc" <<'PY'
import csv, json, sys
v = json.load(open(sys.argv[1] + "/summary.json"))["velocity_separation"]
rows = list(csv.DictReader(open(sys.argv[1] + "/ii_solver.csv")))
assert len(rows) == v["solves"] >= 21, (len(rows), v["solves"])
assert v["failures"] == 0
per = v["krylov_per_solve"] / 2  # two velocity components per solve
worst = max(int(r["krylov"]) for r in rows) / 2
print("%-44s %10.1f %12.2e %10.4f %d %s" % (sys.argv[2], per, v["residual_relative_max"], v["seconds"] / v["solves"],
                                           round(worst), "ok" if v["residual_relative_max"] <= 1.1e-8 else "tol"))
PY
)
  echo "${line% * *}"
  its=$(echo "$line" | awk '{print $(NF-1)}'); ok=$(echo "$line" | awk '{print $NF}')
  [ "$ok" = ok ] && [ "$its" -lt "$best" ] && best=$its
done
[ "$best" -le 100 ] || { echo "FAIL: best preconditioner needs $best > 100 iterations"; exit 1; }
echo "best preconditioner reaching the tolerance: $best Krylov iterations per component and solve"

# Uniqueness: V of the Gresho vortex at t = 0 from two guesses (the same state; on the shear lattice the
# sine mode is an eigenvector of S and any guess converges at once).
for k in wendland_c4 m4; do
  for g in u zero; do
    quiet "$SPH" -options_file "$ROOT/options/gresho.opts" -scene_resolution 64 -velocity_separation ii \
      -sph_kernel $k -ts_max_steps 0 -ii_initial_guess $g -ii_ksp_rtol 1e-10 -output_dir "$W/g_${k}_$g"
  done
done
/usr/bin/python3 - "$W" <<'PY'
import sys
import h5py
import numpy as np
def load(p):
    with h5py.File(p, "r") as f:
        o = np.argsort(f["PartType0/ParticleIDs"][:])
        return f["PartType0/ParticleVelocities"][:][o], f["PartType0/Velocities"][:][o]
for k, limit in (("wendland_c4", 1e-9), ("m4", None)):
    Va, u = load("%s/g_%s_u/snapshot_0000.h5" % (sys.argv[1], k))
    Vb, _ = load("%s/g_%s_zero/snapshot_0000.h5" % (sys.argv[1], k))
    d = np.linalg.norm(Va - Vb) / np.linalg.norm(u)
    print("uniqueness %-12s ||V_u - V_0|| / ||u|| = %.2e (tolerance 1e-10)%s" % (k, d, "" if limit else " (measured)"))
    if limit is not None and not d <= limit:
        raise SystemExit("FAIL: V depends on the initial guess beyond 10x the tolerance")
PY

# Parallel: V after 10 steps on 1 and 2 ranks.
for n in 1 2; do
  quiet mpirun_n $n "$SPH" $SH -ts_max_steps 10 -ii_ksp_rtol 1e-12 -output_dir "$W/p$n"
done
/usr/bin/python3 - "$W" <<'PY'
import sys
import h5py
import numpy as np
def load(p):
    with h5py.File(p, "r") as f:
        o = np.argsort(f["PartType0/ParticleIDs"][:])
        return f["PartType0/ParticleVelocities"][:][o]
a, b = load(sys.argv[1] + "/p1/snapshot_0001.h5"), load(sys.argv[1] + "/p2/snapshot_0001.h5")
d = np.abs(a - b).max() / np.abs(a).max()
print("V on 1 vs 2 ranks after 10 steps: max relative difference %.2e" % d)
if not d <= 1e-8:
    raise SystemExit("FAIL: 1 and 2 ranks differ")
PY

# Level 1 (positions x + dt V implicit, JFNK preconditioned by the level-0 operator): every step
# converges to 1e-8 relative within 10 Newton iterations on the 128^2 shear.
quiet "$SPH" $SH -scene_resolution 128 -ts_max_steps 20 -ii_level 1 -output_dir "$W/l1"
$CHECK value "$W/l1/summary.json" velocity_separation.newton_max "<=" 10
$CHECK value "$W/l1/summary.json" velocity_separation.residual_relative_max "<=" 1e-8
$CHECK value "$W/l1/summary.json" velocity_separation.failures == 0
expect_error "needs -ts_type kdk" $SH -ii_level 1 -ts_type rk

# Thermal equation (METHODS 5.5, -ii_thermal): on the isentropic 1-D sound wave (AV off, rk4 with V
# solved in every stage) the particle-path form conserves each particle's entropy to round-off and
# the fluid form the total energy; each breaks the other's invariant at truncation level.
for th in fluid particle; do
  quiet "$SPH" -scene sound -dim 1 -scene_resolution 128 -scene_amplitude 1e-2 -av_type none -ts_max_time 0.5 \
    -ts_type rk -ts_rk_type 4 -velocity_separation ii -ii_thermal $th -ii_ksp_rtol 1e-12 -output_dir "$W/th_$th"
done
/usr/bin/python3 - "$W" <<'PY'
import sys
import sphio
def energy(d):
    return sphio.summary(d)["conservation"]["energy_rel_drift_max"]
w = sys.argv[1]
ef, ep = sphio.entropy_change(w + "/th_fluid"), sphio.entropy_change(w + "/th_particle")
Ef, Ep = energy(w + "/th_fluid"), energy(w + "/th_particle")
print("thermal fluid:    max entropy change %.2e, energy drift %.2e" % (ef, Ef))
print("thermal particle: max entropy change %.2e, energy drift %.2e" % (ep, Ep))
if not (ep <= 1e-10 and Ef <= 1e-12):
    raise SystemExit("FAIL: particle form must conserve entropy (<= 1e-10), fluid form energy (<= 1e-12)")
if not (ef >= 100 * ep and Ep >= 100 * Ef):
    raise SystemExit("FAIL: the two thermal forms are not distinct")
PY
# ... and the particle form's V travels with the ghosts: 1 and 2 ranks agree (Gresho 32^2, 10 steps).
for n in 1 2; do
  quiet mpirun_n $n "$SPH" -options_file "$ROOT/options/gresho.opts" -scene_resolution 32 -ts_max_steps 10 \
    -velocity_separation ii -ii_thermal particle -ii_ksp_rtol 1e-12 -output_dir "$W/thp$n"
done
$CHECK same "$W/thp1/snapshot_0001.h5" "$W/thp2/snapshot_0001.h5" 1e-10

# ... as does the mass-matrix form (version B: V is the state, u = S V feeds the forces, S A = a).
for n in 1 2; do
  quiet mpirun_n $n "$SPH" -options_file "$ROOT/options/gresho.opts" -scene_resolution 32 -ts_max_steps 10 \
    -velocity_separation ii -ii_form mass_matrix -ii_ksp_rtol 1e-12 -output_dir "$W/mm$n"
done
$CHECK same "$W/mm1/snapshot_0001.h5" "$W/mm2/snapshot_0001.h5" 1e-10
$CHECK value "$W/mm1/summary.json" velocity_separation.failures == 0
# Noise amplification on the Keplerian ring (R 16, 0.8 orbits): the level-0 solve amplifies modes of S
# near sqrt(lambda) by up to ~1/(2 sqrt(lambda)) (5.5x at 1e-2), and in the sheared ring sigma_V passes 1
# within an orbit (the run warns once); at lambda = 1 (gain <= 1.21) V stays near u.
rn=()
for lam in 1e-2 1; do
  ("$SPH" -options_file "$ROOT/options/ring.opts" -scene_resolution 16 -ts_max_time 5 -output_interval 0 \
    -velocity_separation ii -ii_lambda $lam -output_dir "$W/rn$lam" > "$W/rn$lam.log" 2>&1 ||
    { cat "$W/rn$lam.log"; mark_failed "ring, -ii_lambda $lam"; exit 1; }) &
  rn+=($!)
done
wait_for "${rn[@]}"
grep -q "warning: .*sigma_V .* > 1" "$W/rn1e-2.log" && ! grep -q "sigma_V" "$W/rn1.log" ||
  { echo "FAIL: the sigma_V > 1 warning (expected at lambda 1e-2 only)"; exit 1; }
$CHECK value "$W/rn1e-2/summary.json" velocity_separation.sigma_V_max ">=" 1
$CHECK value "$W/rn1/summary.json" velocity_separation.sigma_V_max "<=" 0.1
# Sod with the scheme: energy conserved by kdk, the solve converges every step.
quiet "$SPH" -scene sod -dim 3 -scene_resolution 16 -velocity_separation ii -output_dir "$W/sod"
$CHECK value "$W/sod/summary.json" conservation.energy_rel_drift_max "<=" 1e-3
$CHECK value "$W/sod/summary.json" velocity_separation.failures == 0
# Issue 6 item 6 (Sod 3-D, options/sod3d.opts, L1_density, and the 1-D sound wave's errors within 10%
# of the runs without the scheme): with the constant lambda 1e-2 neither holds (Sod 0.0311 vs 0.0257,
# the deconvolution amplifies the post-shock particle noise; sound L1 v 1.82e-7 vs 1.28e-7, V ~ 1.002 u
# moves the particles off the fluid); -ii_lambda_mode compression raises lambda_i towards
# -ii_lambda_compression (10) where |div u| outweighs |curl u|: measured Sod 0.0259, sound 1.33e-7.
# The suite runs Sod at R = 32 (8x fewer particles, the same claim): 0.02690 vs 0.02631 without the
# scheme (1.022; R = 48: 1.015; R = 64: 1.006), deterministic (the same bits on every CPU and path).
quiet "$SPH" -options_file "$ROOT/options/sod3d.opts" -scene_resolution 32 -output_dir "$W/sod_none"
wait_for $sod_comp
$CHECK vs errors.L1_density "$W/sod_comp" "<=" 1.1 "$W/sod_none"
$CHECK value "$W/sod_comp/summary.json" velocity_separation.failures == 0
$CHECK value "$W/sod_comp/summary.json" velocity_separation.lambda_local_max ">=" 5
quiet "$SPH" -options_file "$ROOT/options/sound1d.opts" -output_dir "$W/snd_none"
quiet "$SPH" -options_file "$ROOT/options/sound1d.opts" -velocity_separation ii -ii_lambda_mode compression \
  -output_dir "$W/snd_comp"
for e in errors.L1_density errors.L1_density_perturbation errors.L1_velocity; do
  $CHECK vs $e "$W/snd_comp" "<=" 1.1 "$W/snd_none"
done
# Migrations on three ranks (Sod 1-D: particles cross the subdomain boundaries every few steps, and not
# on every rank at once): the solvers recreate their vectors collectively (a per-rank test hung here),
# and level 0 and 1 give the 1-rank particles to 1e-8 (measured 4e-11 and 1e-10).
for l in 0 1; do
  quiet "$SPH" -options_file "$ROOT/options/sod1d.opts" -velocity_separation ii -ii_level $l \
    -output_dir "$W/mig1_$l"
  quiet mpirun_n 3 "$SPH" -options_file "$ROOT/options/sod1d.opts" -velocity_separation ii -ii_level $l \
    -output_dir "$W/mig3_$l"
  $CHECK same "$W/mig1_$l/snapshot_0001.h5" "$W/mig3_$l/snapshot_0001.h5" 1e-8
done
echo "ii ok"
