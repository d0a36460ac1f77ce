#!/usr/bin/env bash
# Issue 4, acceptance 4: Sedov 3-D, t = 0.05: shock radius (peak of the binned radial density) within
# 2% of the exact R_s, peak binned density >= 2.6, energy conserved to 1e-2. The suite runs a 56^3
# lattice (175,616 particles, 0.6x the cost of the issue's 64^3) where the claim holds as well:
#   56^3: R_s 0.3425 (the bin next to the exact 0.3475: 1.43%; the bins are 0.005 wide, 1.44% of
#         R_s, so 2% means one bin), peak 2.83, energy drift 1.31e-3; 48^3: 2.9% (two bins), 2.74;
#   64^3 (options/sedov.opts): 1.43%, 2.98, 1.32e-3.
# Spread (scripts/threshold_spread; docs/spread.md): the test's own initial state | the same displaced by
# up to 1e-6 of the spacing, seeds 1, 2, 3. Every run is the same bits on every CPU and -sph_simd path
# (simd_paths.sh), so these realisations (and 1 vs 2 ranks where compared) are the whole spread.
#   56^3: R_s error 1.43%, peak 2.8294, energy 1.31e-3 in every run (bounds 2%, 2.6, 1e-2): the shock
#   position is binned (0.005), so a realisation moves it by a bin or not at all.
source "$(dirname "$0")/common.sh"
quiet "$SPH" -options_file "$ROOT/options/sedov.opts" -scene_resolution 56 -output_dir "$W/sedov"
$CHECK value "$W/sedov" errors.shock_radius_rel_error '<=' 0.02
$CHECK value "$W/sedov" errors.peak_density '>=' 2.6
$CHECK value "$W/sedov" conservation.energy_rel_drift '<=' 1e-2
