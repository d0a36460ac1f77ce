#!/usr/bin/env bash
# Issue 4: blob smoke test at low resolution (R = 2, 24,303 particles) and the contact discontinuity.
#  - blob (DISPH + Cullen-Dehnen as options/blob.opts) to 0.5 tau_KH: the cloud mass fraction starts
#    above 0.5 and decreases (R = 2: 0.82 -> 0.63 in 11 s; R = 3, 82,014 particles: 0.85 -> 0.71 in 48 s;
#    R = 4, 2e5 particles: 0.93 -> 0.74 in 130 s).
#    (At R = 4 DISPH with a constant alpha = 1 drives a cold cloud particle to u <= 0 near 0.4 tau_KH
#    and the run stops with failure.h5; at R = 3 it finishes.)
#  - contact (rho 4 | 1 at P = 2.5, 5 sound crossings, M4, eta 1.2348): the largest |dP|/P sits on
#    the interface particles; DISPH keeps it at 0.14 (0.11 at t = 0), density-energy SPH at 0.48
#    (0.51 at t = 0) with a pressure-gap (METHODS §6.8a). Bounds: DISPH <= 0.2, SSPH >= 0.3.
# Spread (scripts/threshold_spread; docs/spread.md): the test's own initial state | the same displaced by
# up to 1e-6 of the spacing, seeds 1, 2, 3. Every run is the same bits on every CPU and -sph_simd path
# (simd_paths.sh), so these realisations (and 1 vs 2 ranks where compared) are the whole spread.
#   contact DISPH max |dP|/P 0.143 | 0.142 0.150 0.183 (<= 0.2; the largest of all particles, so the widest
#   spread), SSPH 0.480 | 0.463 0.460 0.447 (>= 0.3), DISPH mean 0.0094 | 0.0094 to 0.0096 (<= 0.015).
#   The blob's cloud fraction is checked for its trend only (starts > 0.5, falls).
source "$(dirname "$0")/common.sh"
quiet "$SPH" -scene blob -scene_resolution 2 -sph_formulation disph -av_switch cullen_dehnen -ts_max_time 1.45 -diagnostics_interval 0.145 \
  -output_dir "$W/blob"
/usr/bin/python3 - "$W/blob/timeseries.csv" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
f = [float(r["cloud_mass_fraction"]) for r in rows]
t = [float(r["t_over_tau_kh"]) for r in rows]
print("cloud mass fraction:", " ".join("%.2f:%.3f" % x for x in zip(t, f)))
assert t[-1] >= 0.49 and 0.5 < f[0] <= 1.0 and f[-1] < f[0], "blob cloud mass does not behave"
PY
quiet "$SPH" -options_file "$ROOT/options/contact.opts" -output_dir "$W/c_disph" &
quiet "$SPH" -options_file "$ROOT/options/contact.opts" -sph_formulation ssph -output_dir "$W/c_ssph" &
wait_all
$CHECK value "$W/c_disph" errors.max_dP_over_P '<=' 0.2
$CHECK value "$W/c_ssph" errors.max_dP_over_P '>=' 0.3
$CHECK value "$W/c_disph" errors.mean_dP_over_P '<=' 0.015
