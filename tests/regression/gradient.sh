#!/usr/bin/env bash
# Corrected kernel gradients (-sph_gradient corrected: the pressure force and its work with L_k grad W,
# L_k the inverse moment matrix, exact for the gradient of a linear field; corrected_central keeps
# only the component along x_ij):
#  1. Gresho vortex 64^2 at the peer settings of options/gresho.opts (DISPH, M4, eta 1.2348,
#     SPHENIX): binned L1(v_phi) at t = 1 <= 0.25 x the kernel gradient's (measured 0.024 vs 0.170;
#     128^2: 0.0094 vs 0.147), energy max |dE|/E <= 1e-3 (measured 4e-4; kernel 2.9e-4) and
#     momentum conserved to 1e-13;
#  2. angular momentum: corrected_central conserves it to 1e-12 over half an orbit of the Keplerian
#     ring (the pair force is central); the full correction does not (its drift is printed);
#  3. the same particles on 1 and 2 ranks (10 steps, the matrices travel with the ghosts) to 1e-10.
# The force terms themselves are checked against a direct sum by the BruteForce unit tests.
# Spread (scripts/threshold_spread; docs/spread.md): the test's own initial state | the same displaced by
# up to 1e-6 of the spacing, seeds 1, 2, 3. Every run is the same bits on every CPU and -sph_simd path
# (simd_paths.sh), so these realisations (and 1 vs 2 ranks where compared) are the whole spread.
#   L1 ratio corr/kernel 0.122 | 0.124 0.102 0.128 (bound 0.25); energy 3.79e-4 | 3.70e-4 to 3.71e-4 (1e-3);
#   momentum 3.4e-16 | 1.8e-16 to 3.7e-16 (1e-13); corrected_central L 9.5e-15 | 5.9e-16 to 3.0e-15 (1e-12;
#   the full correction 1.5e-6 in every run); 1 vs 2 ranks, velocity 2.4e-14 | 2.2e-14 to 2.3e-14 (1e-10).
source "$(dirname "$0")/common.sh"
G=(-options_file "$ROOT/options/gresho.opts" -scene_resolution 64)
quiet "$SPH" "${G[@]}" -output_dir "$W/kernel" &
quiet "$SPH" "${G[@]}" -sph_gradient corrected -output_dir "$W/corr" &
wait_all
$CHECK vs errors.L1_vphi_binned "$W/corr" '<=' 0.25 "$W/kernel"
$CHECK value "$W/corr" conservation.energy_rel_drift_max '<=' 1e-3
$CHECK value "$W/corr" conservation.momentum_abs_drift '<=' 1e-13
R=(-options_file "$ROOT/options/ring.opts" -scene_resolution 16 -ts_max_time 3.14159 -output_interval 3.14159)
quiet "$SPH" "${R[@]}" -sph_gradient corrected_central -output_dir "$W/rc" &
quiet "$SPH" "${R[@]}" -sph_gradient corrected -output_dir "$W/rf" &
wait_all
$CHECK value "$W/rc" conservation.angular_momentum_rel_drift '<=' 1e-12
echo "ring, half an orbit: angular momentum drift corrected_central" \
  "$(/usr/bin/python3 -c "import json;print(json.load(open('$W/rc/summary.json'))['conservation']['angular_momentum_rel_drift'])")," \
  "corrected $(/usr/bin/python3 -c "import json;print(json.load(open('$W/rf/summary.json'))['conservation']['angular_momentum_rel_drift'])")"
quiet "$SPH" "${G[@]}" -sph_gradient corrected -ts_max_steps 10 -output_dir "$W/r1"
quiet mpirun_n 2 "$SPH" "${G[@]}" -sph_gradient corrected -ts_max_steps 10 -output_dir "$W/r2"
$CHECK same "$W/r1/snapshot_0001.h5" "$W/r2/snapshot_0001.h5" 1e-10
echo "gradient: OK"
