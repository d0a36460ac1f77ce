#!/usr/bin/env bash
# Issue 2, acceptance 5: Sod 1-D converges: L1_density falls by >= 1.5x per doubling of R.
source "$(dirname "$0")/common.sh"
for R in 200 400 800; do
  quiet "$SPH" -options_file "$ROOT/options/sod1d.opts" -scene_resolution $R -output_dir "$W/r$R"
done
$CHECK ratio errors.L1_density 1.5 "$W/r200" "$W/r400" "$W/r800"
$CHECK value "$W/r800" conservation.energy_rel_drift '<=' 1e-4
