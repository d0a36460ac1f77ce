#!/usr/bin/env bash
# Issue 2, acceptance 6: linear sound wave in 1-D (A = 1e-4, no viscosity, M6 and Wendland C4):
# the L1 error of the wave converges at order >= 1.8 between R = 64 and 256 (one crossing, t = 1).
# The density error is measured with the kernel's constant lattice bias removed (see summary).
source "$(dirname "$0")/common.sh"
for k in m6 wendland_c4; do
  for R in 64 256; do
    quiet "$SPH" -options_file "$ROOT/options/sound1d.opts" -sph_kernel $k -scene_resolution $R -output_dir "$W/$k$R"
  done
  $CHECK order errors.L1_density_perturbation "$W/${k}64" "$W/${k}256" 4 1.8
  $CHECK order errors.L1_velocity "$W/${k}64" "$W/${k}256" 4 1.8
done
