#!/usr/bin/env bash
# Issue 2, acceptance 4: Sod 3-D, R = 64 (73,728 particles), gamma 5/3, M4, eta 1.2348, CFL 0.1,
# t = 0.2: L1_density <= 0.028 (peers: 0.0255-0.028) and total energy drift <= 1e-3.
# Spread (scripts/threshold_spread; docs/spread.md): the test's own initial state | the same displaced by
# up to 1e-6 of the spacing, seeds 1, 2, 3. Every run is the same bits on every CPU and -sph_simd path
# (simd_paths.sh), so these realisations (and 1 vs 2 ranks where compared) are the whole spread.
#   L1 0.02572 | 0.02531 0.02530 0.02532 (<= 0.028, the peers' upper edge), energy 1.60e-5 | 1.47e-5 to
#   1.48e-5 (1e-3).
source "$(dirname "$0")/common.sh"
quiet "$SPH" -options_file "$ROOT/options/sod3d.opts" -output_dir "$W/sod"
$CHECK value "$W/sod" errors.L1_density '<=' 0.028
$CHECK value "$W/sod" conservation.energy_rel_drift '<=' 1e-3
$CHECK value "$W/sod" n_particles '>=' 73728
$CHECK value "$W/sod" n_particles '<=' 73728
# The plot script makes a non-trivial PNG from the run (profiles against the exact solution).
/usr/bin/python3 "$ROOT/scripts/plot_sod.py" "$W/sod/snapshot_0001.h5" -o "$W/sod.png" --riemann "$(dirname "$SPH")/sph_riemann" > /dev/null
/usr/bin/python3 - "$W/sod.png" <<'PY'
import sys
import matplotlib.image as mpimg
img = mpimg.imread(sys.argv[1])
assert img.shape[0] > 400 and img.shape[1] > 600, img.shape
assert img[..., :3].std() > 0.05, "blank image"
print("plot ok", img.shape)
PY
