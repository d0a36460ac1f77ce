#!/usr/bin/env bash
# One rank is the P = 1 case of the same code path: Sod 3-D (R = 32) on 1, 2, 3 and 4 ranks
# (4 also as a 2x2 grid) gives every particle (matched by id) the same position, velocity and u to
# 1e-10 relative, the same conserved totals to 1e-12, and every id exactly once.
# Spread (scripts/threshold_spread; docs/spread.md): the test's own initial state | the same displaced by
# up to 1e-6 of the spacing, seeds 1, 2, 3. Every run is the same bits on every CPU and -sph_simd path
# (simd_paths.sh), so these realisations (and 1 vs 2 ranks where compared) are the whole spread.
#   1 vs 2, 3, 4, 2x2 ranks: velocity 1.5e-12 | 1.1e-12 to 2.2e-12, position 1.9e-14 | 1.5e-14 to 2.7e-14
#   (1e-10); totals 2.6e-14 | 4.0e-16 to 5.0e-15 (1e-12).
source "$(dirname "$0")/common.sh"
quiet "$SPH" -options_file "$ROOT/options/sod3d.opts" -scene_resolution 32 -output_dir "$W/p1" -check_counts
for n in 2 3 4; do
  quiet mpirun_n $n "$SPH" -options_file "$ROOT/options/sod3d.opts" -scene_resolution 32 -output_dir "$W/p$n" -check_counts
  $CHECK same "$W/p1/snapshot_0001.h5" "$W/p$n/snapshot_0001.h5" 1e-10
  $CHECK totals "$W/p1" "$W/p$n" 1e-12
done
quiet mpirun_n 4 "$SPH" -options_file "$ROOT/options/sod3d.opts" -scene_resolution 32 -output_dir "$W/p22" \
  -da_processors_x 2 -da_processors_y 2 -check_counts
$CHECK same "$W/p1/snapshot_0001.h5" "$W/p22/snapshot_0001.h5" 1e-10
$CHECK totals "$W/p1" "$W/p22" 1e-12
# 1-D and 2-D on two ranks as well.
for d in 1 2; do
  o=$([ $d = 1 ] && echo sod1d || echo sod2d); R=$([ $d = 1 ] && echo 400 || echo 64)
  quiet "$SPH" -options_file "$ROOT/options/$o.opts" -scene_resolution $R -output_dir "$W/d${d}p1"
  quiet mpirun_n 2 "$SPH" -options_file "$ROOT/options/$o.opts" -scene_resolution $R -output_dir "$W/d${d}p2" -check_counts
  $CHECK same "$W/d${d}p1/snapshot_0001.h5" "$W/d${d}p2/snapshot_0001.h5" 1e-10
done
