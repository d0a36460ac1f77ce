#!/usr/bin/env bash
# The ambient pressure module (-eos_ambient_pressure P_b: the momentum equation sees P - P_b; u keeps
# the full P dV work and P_b V joins the energy budget). Gresho vortex 64^2, SSPH, M4 (the E0 error
# of the pressure force scales with the pressure level, so removing the part of P that exerts no
# force -- P_b up to the vortex's lowest pressure 5 -- cuts the noise):
#  1. binned L1(v_phi) at t = 1 with P_b = 4.5 <= 0.5 x the run without (measured 0.067 vs 0.176;
#     P_b = 5: 0.051), and no particle ever has P < P_b (tension_fraction_max = 0);
#  2. energy with the P_b V term conserved: max |dE|/E <= 1e-4 (measured 4.0e-5);
#  3. the same particles on 1 and 2 ranks (10 steps) to 1e-10;
#  4. P_b above the core pressure (5.5): the run warns (P - P_b < 0: tensile instability; at
#     P_b = 5.77 the core empties) and the summary records the fraction.
# The force terms themselves are checked against a direct sum by the BruteForce unit tests.
# Spread (scripts/threshold_spread; docs/spread.md): the test's own initial state | the same displaced by
# up to 1e-6 of the spacing, seeds 1, 2, 3. Every run is the same bits on every CPU and -sph_simd path
# (simd_paths.sh), so these realisations (and 1 vs 2 ranks where compared) are the whole spread.
#   L1 ratio on/off 0.380 | 0.343 0.364 0.354 (bound 0.5); energy 4.05e-5 | 3.82e-5 to 3.91e-5 (1e-4);
#   1 vs 2 ranks, velocity 9.4e-15 | 9.5e-15 to 1.1e-14 (1e-10).
source "$(dirname "$0")/common.sh"
G=(-options_file "$ROOT/options/gresho.opts" -scene_resolution 64 -sph_formulation ssph)
quiet "$SPH" "${G[@]}" -output_dir "$W/off" &
quiet "$SPH" "${G[@]}" -eos_ambient_pressure 4.5 -output_dir "$W/on" &
wait_all
$CHECK vs errors.L1_vphi_binned "$W/on" '<=' 0.5 "$W/off"
$CHECK value "$W/on" conservation.energy_rel_drift_max '<=' 1e-4
$CHECK value "$W/on" method.eos_ambient_pressure '<=' 4.5
$CHECK value "$W/on" ambient_pressure.tension_fraction_max '<=' 0
quiet "$SPH" "${G[@]}" -eos_ambient_pressure 4.5 -ts_max_steps 10 -output_dir "$W/r1"
quiet mpirun_n 2 "$SPH" "${G[@]}" -eos_ambient_pressure 4.5 -ts_max_steps 10 -output_dir "$W/r2"
$CHECK same "$W/r1/snapshot_0001.h5" "$W/r2/snapshot_0001.h5" 1e-10
quiet "$SPH" "${G[@]}" -scene_resolution 32 -eos_ambient_pressure 5.5 -ts_max_steps 5 -output_dir "$W/t"
grep -q "warning: -eos_ambient_pressure 5.5 exceeds the pressure" "$W/last.log" || { echo "FAIL: no tension warning"; exit 1; }
$CHECK value "$W/t" ambient_pressure.tension_fraction_max '>=' 0.05
echo "ambient: OK"
