#!/usr/bin/env bash
# Issue 5, acceptance 4-5 (what holds today): the Keplerian ring with the Cullen-Dehnen switch
# conserves angular momentum to < 1e-8 per orbit on 1 and 2 ranks and is intact after 2 orbits by
# the METHODS §6.10 criteria; the isothermal atmosphere stays static (max |v| < 1e-3 c after 10
# sound crossings) and no particle crosses a wall, on 1 and 2 ranks.
source "$(dirname "$0")/common.sh"
ring=(-options_file "$ROOT/options/ring.opts" -ts_max_time 12.566370614359172 -output_interval 0)
quiet "$SPH" "${ring[@]}" -output_dir "$W/ring1"
quiet mpirun_n 2 "$SPH" "${ring[@]}" -output_dir "$W/ring2"
for d in ring1 ring2; do
  $CHECK value "$W/$d" errors.angular_momentum_drift_per_orbit '<' 1e-8
  $CHECK value "$W/$d" errors.displaced_fraction '<' 0.1
  $CHECK value "$W/$d" errors.rms_vphi_deviation '<' 0.1
done
$CHECK totals "$W/ring1" "$W/ring2" 1e-9
quiet "$SPH" -options_file "$ROOT/options/atmosphere.opts" -output_dir "$W/atm1"
quiet mpirun_n 2 "$SPH" -options_file "$ROOT/options/atmosphere.opts" -output_dir "$W/atm2"
for d in atm1 atm2; do
  $CHECK value "$W/$d" errors.max_speed_over_c '<' 1e-3
  $CHECK value "$W/$d" errors.crossed_walls '==' 0
done
