#!/usr/bin/env bash
# Issue 2, acceptance 5: Sod 1-D converges: L1_density falls by >= 1.5x per doubling of R.
# Spread (scripts/threshold_spread; docs/spread.md): the test's own initial state | the same displaced by
# up to 1e-6 of the spacing, seeds 1, 2, 3. Every run is the same bits on every CPU and -sph_simd path
# (simd_paths.sh), so these realisations (and 1 vs 2 ranks where compared) are the whole spread.
#   L1 0.00737 -> 0.00385 -> 0.00199 in every run (ratios 1.91 and 1.94, >= 1.5); energy 4.2e-6
#   in every run (1e-4).
source "$(dirname "$0")/common.sh"
for R in 200 400 800; do
  quiet "$SPH" -options_file "$ROOT/options/sod1d.opts" -scene_resolution $R -output_dir "$W/r$R"
done
$CHECK ratio errors.L1_density 1.5 "$W/r200" "$W/r400" "$W/r800"
$CHECK value "$W/r800" conservation.energy_rel_drift '<=' 1e-4
