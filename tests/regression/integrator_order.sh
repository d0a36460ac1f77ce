#!/usr/bin/env bash
# Issue 5, acceptance 1: temporal order of every explicit integrator on the 1-D sound wave (no
# viscosity, R = 128, amplitude 1e-2, t = 0.5): the error against a run of the same integrator at dt0/16 over the
# steps dt0, dt0/2, dt0/4 (fixed steps, -ts_fixed_dt) converges at kdk >= 1.9, rk4 >= 3.8,
# ssp rks3 >= 2.8 and ARKODE ERK (Zonneveld, order 4) >= 3.8.
# Spread (scripts/threshold_spread; docs/spread.md): the test's own initial state | the same displaced by
# up to 1e-6 of the spacing, seeds 1, 2, 3. Every run is the same bits on every CPU and -sph_simd path
# (simd_paths.sh), so these realisations (and 1 vs 2 ranks where compared) are the whole spread.
#   orders on the lattice: kdk 2.01 2.07, rk4 4.00 3.98, ssp 3.00 3.02, ARKODE ERK 4.00 3.98 (deterministic).
#   A claim for the smooth lattice flow: jittered by 1e-6 the coarsest step is not yet asymptotic (kdk
#   error at dt0 2.2e-4 to 2.9e-4 against 4.2e-6, order 7.2-7.5 then 1.91-2.04; rk4 2.9-3.3 then 3.96-4.01).
source "$(dirname "$0")/common.sh"
run() { # name dt options...
  local name=$1 dt=$2; shift 2
  quiet "$SPH" -options_file "$ROOT/options/sound1d.opts" -ts_max_time 0.5 -scene_amplitude 1e-2 -sph_h_tolerance 1e-14 -ts_fixed_dt "$dt" "$@" \
    -output_dir "$W/$name"
}
order() { # name min_order options...
  local name=$1 min=$2; shift 2
  run "${name}_0" 0.005 "$@"
  run "${name}_1" 0.0025 "$@"
  run "${name}_2" 0.00125 "$@"
  run "${name}_ref" 0.0003125 "$@"
  /usr/bin/python3 "$ROOT/tests/regression/temporal_order.py" "$min" "$name" "$W/${name}_ref" \
    "$W/${name}_0" "$W/${name}_1" "$W/${name}_2"
}
order kdk 1.9 -ts_type kdk
order rk4 3.8 -ts_type rk -ts_rk_type 4
order ssp_rks3 2.8 -ts_type ssp -ts_ssp_type rks3
order arkode_erk4 3.8 -integrator arkode -arkode_erk_table ZONNEVELD_5_3_4 -arkode_fixed_step
