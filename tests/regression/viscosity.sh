#!/usr/bin/env bash
# The von Neumann-Richtmyer-Landshoff viscosity (-av_type vnr): a bulk viscous pressure
# q = alpha rho h |div v| (c + beta h |div v|) where the matrix-corrected div v < 0, added like the
# pressure. It captures shocks and leaves shear alone:
#  1. sinusoidal shear 64^2 (options/shear.opts) at fixed alpha = 1: nu_eff <= 0.05 x that of the
#     Monaghan-97 form (measured -4.9e-5 vs 1.43e-3) and within 2e-6 of the inviscid run (the floor
#     of the mode fit; measured 1.5e-8 apart);
#  2. Sod 1-D (options/sod1d.opts): L1_density <= 6e-3 against the exact solution (measured 0.0046;
#     monaghan97 0.0039), energy conserved to 1e-4;
#  3. Gresho 64^2 (options/gresho.opts) at fixed alpha = 1: binned L1(v_phi) <= 0.6 x the Monaghan-97
#     form's (measured 0.140 vs 0.312);
#  4. Sedov 32^3 (options/sedov.opts, cold gas): the blast runs (the viscous heating is never negative)
#     with the shock radius within 8% of the exact one (measured 5.7%; monaghan97 4.3%);
#  5. the same particles on 1 and 2 ranks (10 steps; q travels with the ghosts) to 1e-10.
# The force terms are checked against a direct sum by the BruteForce unit tests (cases 26-30).
# Spread (scripts/threshold_spread; docs/spread.md): the test's own initial state | the same displaced by
# up to 1e-6 of the spacing, seeds 1, 2, 3. Every run is the same bits on every CPU and -sph_simd path
# (simd_paths.sh), so these realisations (and 1 vs 2 ranks where compared) are the whole spread.
#   nu_eff ratio -0.034 in every run (0.05), 4.4e-9 from the inviscid floor in every run (2e-6); Sod L1
#   0.004621, energy 8.7e-6 in every run (6e-3, 1e-4); Gresho ratio 0.466 | 0.486 0.464 0.470 (<= 0.6);
#   Sedov 32^3 5.75% in every run (8%); 1 vs 2 ranks 6.8e-14 | 4.5e-14 to 5.7e-14 (1e-10).
source "$(dirname "$0")/common.sh"
S=(-options_file "$ROOT/options/shear.opts" -av_switch none -av_alpha 1)
G=(-options_file "$ROOT/options/gresho.opts" -scene_resolution 64 -av_switch none -av_alpha 1)
# Two lanes of one-rank runs (the Sedov blast takes as long as all the others together); checks after.
lane_a() {
  quiet "$SPH" -options_file "$ROOT/options/sedov.opts" -scene_resolution 32 -av_type vnr -output_dir "$W/sedov"
  quiet "$SPH" "${S[@]}" -av_type vnr -ts_max_steps 10 -output_dir "$W/r1"
}
lane_b() {
  quiet "$SPH" "${S[@]}" -output_dir "$W/sm"
  quiet "$SPH" "${S[@]}" -av_type vnr -output_dir "$W/sv"
  quiet "$SPH" "${S[@]}" -av_type none -output_dir "$W/sn"
  quiet "$SPH" -options_file "$ROOT/options/sod1d.opts" -av_type vnr -output_dir "$W/sod"
  quiet "$SPH" "${G[@]}" -output_dir "$W/gm"
  quiet "$SPH" "${G[@]}" -av_type vnr -output_dir "$W/gv"
}
lane_a &
lane_b &
wait_all
$CHECK vs errors.nu_eff "$W/sv" '<=' 0.05 "$W/sm"
nu() { /usr/bin/python3 -c "import json;print(json.load(open('$1/summary.json'))['errors']['nu_eff'])"; }
v=$(nu "$W/sv"); n=$(nu "$W/sn")
echo "shear 64^2, alpha 1: nu_eff vnr $v, inviscid $n"
/usr/bin/python3 -c "import sys; sys.exit(0 if abs($v - $n) <= 2e-6 else 1)" ||
  { echo "FAIL: the vnr viscosity acts on the shear"; exit 1; }
$CHECK value "$W/sod" errors.L1_density '<=' 6e-3
$CHECK value "$W/sod" conservation.energy_rel_drift_max '<=' 1e-4
$CHECK vs errors.L1_vphi_binned "$W/gv" '<=' 0.6 "$W/gm"
$CHECK value "$W/sedov" errors.shock_radius_rel_error '<=' 0.08
quiet mpirun_n 2 "$SPH" "${S[@]}" -av_type vnr -ts_max_steps 10 -output_dir "$W/r2"
$CHECK same "$W/r1/snapshot_0001.h5" "$W/r2/snapshot_0001.h5" 1e-10
echo "viscosity: OK"
