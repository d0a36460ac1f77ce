#!/usr/bin/env bash
# Individual power-of-two time steps, -ts_type kdk_block (issue 33). Measured values on Zen 5; the runs are
# deterministic (the same bits on every -sph_simd path), so the spread is 1 vs 2 ranks where stated.
# - One level: Sod 1-D at a fixed step of 2^-10 to t = 2^-3 puts every particle on one level; the state
#   is kdk's to round-off (measured 1.0e-15; bound 1e-12).
# - The frame of an active evaluation (the particles that can pair with an active one, sph/active_region.hpp)
#   gives the accelerations of the frame of every particle (-test_block_frame, h tolerance 1e-10): Sedov 3-D
#   R = 32 to t = 0.01 on 1 and 2 ranks, 6.2e-9 and 4.9e-9, and the ring (2-D, a larger inactive support
#   reaching an active particle) 3.9e-11; bound 1e-7. Before its distance transform was fixed the ring gave
#   1.7e-3.
# - Sedov 3-D R = 32 to t = 0.05 against kdk (options/sedov.opts): the same shock radius bin (0.3325, bins
#   of 0.005), peak density 2.3252 vs 2.3158 (+0.4%; bound 2%), energy drift 5.4e-4 (kdk 1.27e-3; bound
#   2e-3), 8.6% of the updates of every particle at every substep (bound 15%).
# - Without the limiter (-ts_block_limiter -1) the cold particles ahead of the shock keep steps of the whole
#   run and it overruns them: energy error 6.05, shock radius 0.2825 (required >= 0.5 and <= 0.31).
# - 1 vs 2 ranks: Noh 2-D 64^2 for 50 substeps, 2.2e-16 (bound 1e-12).
# - Restart at a synchronisation point (an output time) bitwise; from a snapshot between two (-ts_max_steps)
#   refused in one line; unsupported options refused in one line (DISPH among them: with its inactive
#   particles' energy density unpredicted, Noh 2-D reached a plateau of 4.0 at t = 0.1 against kdk's 9.3).
source "$(dirname "$0")/common.sh"

# One level: kdk_block is kdk.
ONE="-options_file $ROOT/options/sod1d.opts -ts_fixed_dt 0.0009765625 -ts_max_time 0.125"
quiet "$SPH" $ONE -output_dir "$W/one_kdk"
quiet "$SPH" $ONE -ts_type kdk_block -output_dir "$W/one_block"
$CHECK same "$W/one_kdk/snapshot_0001.h5" "$W/one_block/snapshot_0001.h5" 1e-12
$CHECK value "$W/one_block/summary.json" block_steps.update_fraction == 1

# The active frame against every particle's.
FC="-ts_type kdk_block -sph_h_tolerance 1e-10 -test_block_frame"
SED32="-options_file $ROOT/options/sedov.opts -scene_resolution 32"
quiet "$SPH" $SED32 $FC -ts_max_time 0.01 -output_dir "$W/fc1" &
quiet mpirun_n 2 "$SPH" $SED32 $FC -ts_max_time 0.01 -output_dir "$W/fc2" &
wait_all
quiet "$SPH" -options_file "$ROOT/options/ring.opts" -av_switch balsara $FC -ts_max_steps 36 -output_dir "$W/fcr"
for d in fc1 fc2 fcr; do $CHECK value "$W/$d/summary.json" block_steps.frame_check_max_rel_difference '<=' 1e-7; done

# Sedov against kdk, and without the limiter.
quiet "$SPH" $SED32 -output_dir "$W/sed_kdk" &
quiet "$SPH" $SED32 -ts_type kdk_block -output_dir "$W/sed_block" &
wait_all
quiet "$SPH" $SED32 -ts_type kdk_block -ts_block_limiter -1 -output_dir "$W/sed_off"
$CHECK vs errors.shock_radius "$W/sed_block" '<=' 1.0 "$W/sed_kdk"
$CHECK vs errors.shock_radius "$W/sed_block" '>=' 1.0 "$W/sed_kdk"
$CHECK vs errors.peak_density "$W/sed_block" '<=' 1.02 "$W/sed_kdk"
$CHECK vs errors.peak_density "$W/sed_block" '>=' 0.98 "$W/sed_kdk"
$CHECK value "$W/sed_block/summary.json" conservation.energy_rel_drift '<=' 2e-3
$CHECK value "$W/sed_block/summary.json" block_steps.update_fraction '<=' 0.15
$CHECK value "$W/sed_off/summary.json" conservation.energy_rel_drift '>=' 0.5
$CHECK value "$W/sed_off/summary.json" errors.shock_radius '<=' 0.31

# 1 vs 2 ranks.
NOH="-options_file $ROOT/options/noh.opts -ts_type kdk_block -ts_max_steps 50"
quiet "$SPH" $NOH -output_dir "$W/noh1" &
quiet mpirun_n 2 "$SPH" $NOH -output_dir "$W/noh2" &
wait_all
$CHECK same "$W/noh1/snapshot_0001.h5" "$W/noh2/snapshot_0001.h5" 1e-12

# Restarts: at an output time bitwise, between synchronisation points refused.
RS="$SED32 -ts_type kdk_block -ts_max_time 0.02 -output_interval 0.01"
quiet "$SPH" $RS -output_dir "$W/rs_full"
quiet "$SPH" -restart "$W/rs_full/snapshot_0001.h5" -output_dir "$W/rs_half"
$CHECK same "$W/rs_full/snapshot_0002.h5" "$W/rs_half/snapshot_0002.h5" 0
expect_error "between the synchronisation points" -restart "$W/noh1/snapshot_0001.h5"

# Bad input.
expect_error "kdk_block: not with -av_switch cullen_dehnen" $SED32 -ts_type kdk_block -av_switch cullen_dehnen
expect_error "kdk_block: not with -velocity_separation" -options_file "$ROOT/options/shear.opts" -ts_type kdk_block -velocity_separation ii
expect_error "ts_block_levels" $SED32 -ts_type kdk_block -ts_block_levels 0
expect_error "kdk_block: not with -sph_formulation disph" $SED32 -ts_type kdk_block -sph_formulation disph
echo "block_steps: all checks passed"
