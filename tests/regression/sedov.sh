#!/usr/bin/env bash
# Issue 4, acceptance 4: Sedov 3-D on a 64^3 lattice, t = 0.05: shock radius (peak of the binned
# radial density) within 2% of the exact R_s, peak binned density >= 2.6.
source "$(dirname "$0")/common.sh"
quiet "$SPH" -options_file "$ROOT/options/sedov.opts" -output_dir "$W/sedov"
$CHECK value "$W/sedov" errors.shock_radius_rel_error '<=' 0.02
$CHECK value "$W/sedov" errors.peak_density '>=' 2.6
$CHECK value "$W/sedov" conservation.energy_rel_drift '<=' 1e-2
