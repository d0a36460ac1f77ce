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
