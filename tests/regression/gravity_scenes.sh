#!/usr/bin/env bash
# Issue 5, acceptance 4-5: the Keplerian ring with the Cullen-Dehnen switch conserves angular momentum
# to < 1e-8 per orbit on 1 and 2 ranks and is intact after 2 orbits by the METHODS §6.10 criteria;
# with the switch on reconstructed velocities above a floor of 4 (options/ring_cd.opts, whose 12
# orbits at R = 32 are a study: scripts/realisations, README) it is intact after 4.5 orbits at R = 16
# (measured: breaks at 6.8; with the switch's usual floor 0 at 3.7); the isothermal atmosphere stays
# static (max |v| < 1e-3 c after 10 sound crossings) and no particle crosses a wall, on 1 and 2 ranks;
# Rayleigh-Taylor grows with DISPH; the tapered annulus starts in equilibrium; the ring's survival
# figures, and what the ring's and the atmosphere's summaries accumulate over a run, are the same
# after a restart.
# Spread (scripts/threshold_spread; docs/spread.md): the test's own initial state | the same displaced by
# up to 1e-6 of the spacing, seeds 1, 2, 3. Every run is the same bits on every CPU and -sph_simd path
# (simd_paths.sh), so these realisations (and 1 vs 2 ranks where compared) are the whole spread.
#   ring_cd survival 4.5 orbits in every run, i.e. to the end of the run (>= 4.49; it breaks at 6.8),
#   displaced 0.021 | 0.021 to 0.025 (< 0.1), L drift 2.6e-15 | 1.2e-15 to 1.6e-15 per orbit (< 1e-8);
#   ring alpha = 1 (1 and 2 ranks): L 1.0e-14 | 1.3e-15 to 4.5e-15 (< 1e-8), displaced 0.0121 | 0.0112 to
#   0.0138 (< 0.1), rms v_phi 0.0172 | 0.0172 (< 0.1), survival 2.00 in every run (reported);
#   totals 1 vs 2 ranks 9.8e-13 at most (1e-9).
#   The atmosphere's "static" claim is one for the lattice: max |v|/c 2.9e-4 and 2.0e-4 (< 1e-3) on it,
#   2.8e-3 to 3.2e-3 on the jittered states (a 1e-6 displacement is not a hydrostatic state and the column
#   rings); RT grows in every run (DISPH).
source "$(dirname "$0")/common.sh"
ring=(-options_file "$ROOT/options/ring.opts" -ts_max_time 12.566370614359172 -output_interval 0)
quiet "$SPH" "${ring[@]}" -output_dir "$W/ring1" &
# ... and with a fixed alpha = 1 (R = 16, 4 orbits) it breaks (2.1 orbits): the summary's survival by
# the criterion and by the criterion held for a quarter orbit, recomputed here from the time series;
# restarted from the snapshot at 3 orbits its summary is the uninterrupted run's (the scene's history
# travels in the snapshot: without it the restart reported survival 3.1 and nu_eff 0).
quiet "$SPH" -options_file "$ROOT/options/ring.opts" -scene_resolution 16 -av_switch none -av_alpha 1 \
  -ts_max_time 25.13 -output_interval 6.283185307179586 -output_dir "$W/ring_a1" &
wait_all
quiet "$SPH" -options_file "$ROOT/options/ring_cd.opts" -scene_resolution 16 -ts_max_time 28.274333882308138 \
  -output_interval 0 -output_dir "$W/ring_cd" &
quiet "$SPH" -restart "$W/ring_a1/snapshot_0003.h5" -output_dir "$W/ring_a1r"
/usr/bin/python3 - "$W/ring_a1" "$W/ring_a1r" <<'PY'
import json, sys
a, b = (json.load(open(d + "/summary.json"))["errors"] for d in sys.argv[1:])
bad = [k for k in a if a[k] != b.get(k)]
print("ring restarted at 3 orbits: %d summary errors, %d differ %s" % (len(a), len(bad), bad))
sys.exit("FAIL: the restarted ring's summary differs" if bad else 0)
PY
/usr/bin/python3 - "$W/ring_a1" <<'PY'
import csv, json, math, sys
rows = list(csv.DictReader(open(sys.argv[1] + "/timeseries.csv")))
t = [float(r["time"]) / (2 * math.pi) for r in rows]
b = [float(r["rms_vphi_deviation"]) > 0.1 or float(r["displaced_fraction"]) > 0.1 for r in rows]
first = next(t[k] for k in range(len(t)) if b[k])
runs = [k for k in range(len(t)) if b[k] and (k == 0 or not b[k - 1])]  # starts of runs of broken samples
def end(k):
    while k + 1 < len(t) and b[k + 1]:
        k += 1
    return k
sus = next(t[k] for k in runs if end(k) == len(t) - 1 or t[end(k)] - t[k] >= 0.25)
e = json.load(open(sys.argv[1] + "/summary.json"))["errors"]
print("ring, alpha = 1: survival %.2f orbits (recomputed %.2f), sustained %.2f (recomputed %.2f)" % (
    e["survival_orbits"], first, e["survival_orbits_sustained"], sus))
ok = abs(e["survival_orbits"] - first) < 1e-9 and abs(e["survival_orbits_sustained"] - sus) < 1e-9 and first < 4
sys.exit(0 if ok else "FAIL: the ring's survival times")
PY
wait_all
$CHECK value "$W/ring_cd" errors.survival_orbits '>=' 4.49
$CHECK value "$W/ring_cd" errors.displaced_fraction '<' 0.1
$CHECK value "$W/ring_cd" errors.angular_momentum_drift_per_orbit '<' 1e-8
quiet mpirun_n 2 "$SPH" "${ring[@]}" -output_dir "$W/ring2"
for d in ring1 ring2; do
  $CHECK value "$W/$d" errors.angular_momentum_drift_per_orbit '<' 1e-8
  $CHECK value "$W/$d" errors.displaced_fraction '<' 0.1
  $CHECK value "$W/$d" errors.rms_vphi_deviation '<' 0.1
done
$CHECK totals "$W/ring1" "$W/ring2" 1e-9
# The annulus with Gaussian edge tapers starts in equilibrium: after half an orbit (R = 16) its
# particles have moved <= 1/4 as far as the sharp-edged annulus's, whose edges blow out (measured
# 0.09 vs 0.66 ring spacings rms).
an=(-options_file "$ROOT/options/ring.opts" -scene_variant annulus -scene_resolution 16 -ts_max_time 3.14159)
quiet "$SPH" "${an[@]}" -scene_width 0.1 -output_dir "$W/an_taper" &
quiet "$SPH" "${an[@]}" -output_dir "$W/an_sharp" &
wait_all
/usr/bin/python3 - "$W" <<'PY'
import json, sys
t, s = (json.load(open("%s/%s/summary.json" % (sys.argv[1], d)))["errors"]["radial_displacement_rms_over_dr"]
        for d in ("an_taper", "an_sharp"))
print("annulus after half an orbit: rms displacement %.3f (tapered) vs %.3f (sharp) ring spacings" % (t, s))
sys.exit(0 if t <= 0.25 * s else "FAIL: the tapered annulus is not in equilibrium")
PY
quiet "$SPH" -options_file "$ROOT/options/atmosphere.opts" -output_interval 5 -output_dir "$W/atm1"
quiet mpirun_n 2 "$SPH" -options_file "$ROOT/options/atmosphere.opts" -output_dir "$W/atm2"
# Restarted at 5 sound crossings, the largest speed over the run (reached at t = 0.5) is kept.
quiet "$SPH" -restart "$W/atm1/snapshot_0001.h5" -output_dir "$W/atm1r"
$CHECK vs errors.max_speed_over_c_during_run "$W/atm1r" '==' 1 "$W/atm1"
# The scene's own defaults (the same kernel, eta and viscosity) in 1-D and 3-D, gravity down the
# last axis of each: static as well over two sound crossings (measured 1.4e-4 and 1.3e-4 c).
quiet "$SPH" -scene atmosphere -dim 1 -ts_max_time 2 -output_dir "$W/atm_1d" &
quiet "$SPH" -scene atmosphere -dim 3 -scene_resolution 32 -ts_max_time 2 -output_dir "$W/atm_3d" &
wait_all
for d in atm1 atm2 atm_1d atm_3d; do
  $CHECK value "$W/$d" errors.max_speed_over_c '<' 1e-3
  $CHECK value "$W/$d" errors.crossed_walls '==' 0
done
# Issue 5, acceptance 6: Rayleigh-Taylor (options/rt.opts: DISPH, Wendland C4, t = 3): the seeded
# mode grows from 0.005 (t = 0.5) to >= 0.05, and standard SPH — which suppresses the instability
# at this resolution — stays below half of DISPH's amplitude.
quiet "$SPH" -options_file "$ROOT/options/rt.opts" -output_interval 0 -output_dir "$W/rt_disph" &
quiet "$SPH" -options_file "$ROOT/options/rt.opts" -output_interval 0 -sph_formulation ssph \
  -output_dir "$W/rt_ssph" &
wait_all
$CHECK value "$W/rt_disph" errors.mode_amplitude '>=' 0.05
$CHECK value "$W/rt_disph" errors.bubble_height '>=' 0.03
/usr/bin/python3 - "$W" <<'PY'
import json, sys
d, s = (json.load(open("%s/rt_%s/summary.json" % (sys.argv[1], f)))["errors"]["mode_amplitude"] for f in ("disph", "ssph"))
print("RT mode amplitude at t = 3: DISPH %.4f, SSPH %.4f" % (d, s))
if not s < 0.5 * d:
    sys.exit("FAIL: SSPH mode %.4f not below half of DISPH's %.4f" % (s, d))
PY
