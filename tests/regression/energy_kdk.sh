#!/usr/bin/env bash
# Issue 5, acceptance 3: kdk keeps the total energy bounded (no secular drift) over 2000 steps on
# the uniform state (3-D lattice, Wendland C4 -- the M4 cubic lattice is unstable -- moving at Mach
# 0.5 through the periodic box) and on the 1-D sound
# wave (A = 1e-2, no viscosity): max over the run of |E - E0| / E0 <= 1e-5.
# Spread (scripts/threshold_spread; docs/spread.md): the test's own initial state | the same displaced by
# up to 1e-6 of the spacing, seeds 1, 2, 3. Every run is the same bits on every CPU and -sph_simd path
# (simd_paths.sh), so these realisations (and 1 vs 2 ranks where compared) are the whole spread.
#   uniform 1.2e-7 | 3.6e-7 3.0e-7 3.0e-7 (<= 1e-5), sound 9.5e-10 | 1.0e-9 in every seed. Jittered, the
#   uniform lattice is not an equilibrium and relaxes, which raises the error 3x (it was 1.5e-5, above the
#   bound, with the reversed H prediction, whose wrong guesses sent most particles down the robust path
#   each step); 2000 steps in every run.
source "$(dirname "$0")/common.sh"
quiet "$SPH" -scene uniform -dim 3 -scene_resolution 12 -sph_kernel wendland_c4 -sph_eta 1.6 -scene_velocity 0.645,0,0 -ts_max_steps 2000 \
  -ts_max_time 1e9 -diagnostics_interval 0.5 -output_dir "$W/uniform"
quiet "$SPH" -options_file "$ROOT/options/sound1d.opts" -scene_amplitude 1e-2 -ts_max_steps 2000 -ts_max_time 1e9 \
  -diagnostics_interval 0.5 -output_dir "$W/sound"
for d in uniform sound; do
  $CHECK value "$W/$d" conservation.energy_rel_drift_max '<=' 1e-5
  $CHECK value "$W/$d" integrator.steps '>=' 2000
done
