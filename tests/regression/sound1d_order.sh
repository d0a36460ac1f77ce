#!/usr/bin/env bash
# Issue 2, acceptance 6: linear sound wave in 1-D (A = 1e-4, no viscosity, M6 and Wendland C4):
# the L1 error of the wave converges at order >= 1.8 between R = 64 and 256 (one crossing, t = 1).
# The density error is measured with the kernel's constant lattice bias removed (see summary).
# Spread (scripts/threshold_spread; docs/spread.md): the test's own initial state | the same displaced by
# up to 1e-6 of the spacing, seeds 1, 2, 3. Every run is the same bits on every CPU and -sph_simd path
# (simd_paths.sh), so these realisations (and 1 vs 2 ranks where compared) are the whole spread.
#   orders on the lattice 1.91 1.91 (M6), 1.90 1.89 (C4) (>= 1.8, deterministic). A claim for the lattice:
#   the amplitude 1e-4 wave at R = 256 has an error of 3.7e-8, below the density noise a 1e-6 jitter makes
#   (5.4e-7), so jittered runs measure the noise (orders -0.02 to 0.05).
source "$(dirname "$0")/common.sh"
for k in m6 wendland_c4; do
  for R in 64 256; do
    quiet "$SPH" -options_file "$ROOT/options/sound1d.opts" -sph_kernel $k -scene_resolution $R -output_dir "$W/$k$R"
  done
  $CHECK order errors.L1_density_perturbation "$W/${k}64" "$W/${k}256" 4 1.8
  $CHECK order errors.L1_velocity "$W/${k}64" "$W/${k}256" 4 1.8
done
