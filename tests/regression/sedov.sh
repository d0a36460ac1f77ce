#!/usr/bin/env bash
# Issue 4, acceptance 4: Sedov 3-D, t = 0.05: shock radius (peak of the binned radial density) within
# 2% of the exact R_s, peak binned density >= 2.6, energy conserved to 1e-2. The suite runs a 56^3
# lattice (175,616 particles, 0.6x the cost of the issue's 64^3) where the claim holds as well:
#   56^3: R_s 0.3425 (the bin next to the exact 0.3475: 1.43%; the bins are 0.005 wide, 1.44% of
#         R_s, so 2% means one bin), peak 2.83, energy drift 1.31e-3; 48^3: 2.9% (two bins), 2.74;
#   64^3 (options/sedov.opts): 1.43%, 2.98, 1.32e-3.
source "$(dirname "$0")/common.sh"
quiet "$SPH" -options_file "$ROOT/options/sedov.opts" -scene_resolution 56 -output_dir "$W/sedov"
$CHECK value "$W/sedov" errors.shock_radius_rel_error '<=' 0.02
$CHECK value "$W/sedov" errors.peak_density '>=' 2.6
$CHECK value "$W/sedov" conservation.energy_rel_drift '<=' 1e-2
