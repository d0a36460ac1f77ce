#!/usr/bin/env bash
# Issue 4, acceptance 1, 2, 5 and 8: the contact-discontinuity and shock scenes.
#  1. Square (peer setup, options/square.opts), t = 4: DISPH mean |dP|/P <= 0.005 with >= 99.5% of the
#     heavy particles inside; SSPH alongside is worse on both (peer: 0.0046/99.55% and 0.0152/94.4%).
#  2. KH sharp interface (options/kh_sharp.opts): M(1.25) >= 0.098, growing from M(0) ~ 0.042; the
#     kernel-interpolated density map is a non-trivial PNG.
#  5. Noh 2-D: plateau within 10% of 16, no particle still falling in behind the shock.
source "$(dirname "$0")/common.sh"
quiet "$SPH" -options_file "$ROOT/options/square.opts" -output_dir "$W/sq_disph" &
quiet "$SPH" -options_file "$ROOT/options/square.opts" -sph_formulation ssph -output_dir "$W/sq_ssph" &
wait_all
$CHECK value "$W/sq_disph" errors.mean_dP_over_P '<=' 0.005
$CHECK value "$W/sq_disph" errors.heavy_inside_fraction '>=' 0.995
D=$(/usr/bin/python3 -c "import json;print(json.load(open('$W/sq_disph/summary.json'))['errors']['mean_dP_over_P'])")
$CHECK value "$W/sq_ssph" errors.mean_dP_over_P '>' "$D"
$CHECK value "$W/sq_ssph" errors.heavy_inside_fraction '<' 0.995
# Reported, not asserted: the t = 4 value is one sample of a noise-saturated state; its mean over the
# second half of the run is the realisation-robust figure (DISPH ~0.0053: see the README, -sph_h_predict).
for f in disph ssph; do /usr/bin/python3 -c "
import csv; r=[x for x in csv.DictReader(open('$W/sq_$f/timeseries.csv')) if float(x['time']) >= 2]
print('square $f: mean |dP|/P averaged over t in [2, 4]: %.4f (%d samples)' % (sum(float(x['mean_dP_over_P']) for x in r) / len(r), len(r)))"
done

quiet "$SPH" -options_file "$ROOT/options/kh_sharp.opts" -output_dir "$W/kh" &
quiet "$SPH" -options_file "$ROOT/options/noh.opts" -output_dir "$W/noh" &
wait_all
$CHECK value "$W/kh" errors.mode_amplitude '>=' 0.098
/usr/bin/python3 - "$W/kh/timeseries.csv" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
M = [(float(r["time"]), float(r["mode_amplitude"])) for r in rows]
print("M(t):", " ".join("%.2f:%.4f" % m for m in M[::5]))
assert 0.035 < M[0][1] < 0.05, "M(0) = %g" % M[0][1]
quarter = [m for t, m in M if abs(t / 0.25 - round(t / 0.25)) < 1e-6]
assert all(b > a for a, b in zip(quarter, quarter[1:])), "M(t) does not grow: %s" % quarter
PY
/usr/bin/python3 "$ROOT/scripts/plot_scene.py" "$W/kh" > /dev/null
/usr/bin/python3 - "$W/kh/map_density.png" <<'PY'
import sys
import matplotlib.image as mpimg
img = mpimg.imread(sys.argv[1])
assert img.shape[0] > 300 and img[..., :3].std() > 0.05, "blank map"
print("density map ok", img.shape)
PY
$CHECK value "$W/noh" errors.plateau_density '>=' 14.4
$CHECK value "$W/noh" errors.plateau_density '<=' 17.6
$CHECK value "$W/noh" errors.penetrating_particles '<=' 0
