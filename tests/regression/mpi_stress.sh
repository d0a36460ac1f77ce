#!/usr/bin/env bash
# Issue 3, acceptance 1 and 2.
# (a) A 3-D periodic box of randomly placed particles with random velocities (Mach ~1), 20 steps:
#     every particle (by id) has the same x, v, u on 1, 2, 3, 4 (and 2x2) ranks to 1e-10, and the
#     conserved totals agree to 1e-12.
# (b) Advection: a uniform periodic lattice moving with a uniform velocity crosses the box 5 times
#     on 1, 2 and 4 ranks: the particle count is conserved exactly (checked after every migrate),
#     every id is present once, and the density stays uniform to 1e-10. (M6: a simple cubic
#     lattice is itself unstable with M4 at eta = 1.2348 -- round-off grows into a glass within a
#     few time units even at rest -- which is physics, not the machinery under test.)
# Spread (scripts/threshold_spread; docs/spread.md): the test's own initial state | the same displaced by
# up to 1e-6 of the spacing, seeds 1, 2, 3. Every run is the same bits on every CPU and -sph_simd path
# (simd_paths.sh), so these realisations (and 1 vs 2 ranks where compared) are the whole spread.
#   (a) 1 vs 2, 3, 4, 2x2 ranks: velocity 2.5e-15 | 1.7e-15 to 5.5e-15 (1e-10); totals 5.0e-15 | 0 to 2.9e-15
#   (1e-12). (b) is a claim for the lattice by construction (uniform density 2.5e-14, < 1e-10); jittered
#   states are not uniform (5.0e-7 to 5.3e-7).
source "$(dirname "$0")/common.sh"
R="-scene random -dim 3 -scene_resolution 20 -ts_max_steps 20 -check_counts -progress_interval 100"
quiet "$SPH" $R -output_dir "$W/r1"
for n in 2 3 4; do
  quiet mpirun_n $n "$SPH" $R -output_dir "$W/r$n"
  $CHECK same "$W/r1/snapshot_0001.h5" "$W/r$n/snapshot_0001.h5" 1e-10
  $CHECK totals "$W/r1" "$W/r$n" 1e-12
done
quiet mpirun_n 4 "$SPH" $R -output_dir "$W/r22" -da_processors_x 2 -da_processors_y 2
$CHECK same "$W/r1/snapshot_0001.h5" "$W/r22/snapshot_0001.h5" 1e-10
A="-scene uniform -dim 3 -scene_resolution 16 -sph_kernel m6 -scene_velocity 1.0,0.5,0.25 -av_type monaghan97 -ts_max_time 5
   -check_counts -progress_interval 100 -balance_interval 20 -balance_threshold 1.0"
for n in 1 2 4; do
  quiet mpirun_n $n "$SPH" $A -output_dir "$W/a$n"
  $CHECK value "$W/a$n" time '>=' 5
  $CHECK value "$W/a$n" errors.density_nonuniformity '<' 1e-10
  $CHECK value "$W/a$n" errors.max_speed_over_c '<' 1e-10
  [ $n -gt 1 ] && $CHECK value "$W/a$n" timing.migrations '>=' 10
  $CHECK same "$W/a1/snapshot_0001.h5" "$W/a$n/snapshot_0001.h5" 1e-10
done
