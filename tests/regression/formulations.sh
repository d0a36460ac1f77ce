#!/usr/bin/env bash
# Issue 4, acceptance 1, 2, 5 and 8: the contact-discontinuity and shock scenes.
#  1. Square (peer setup, options/square.opts), t = 4: DISPH keeps the heavy square in pressure
#     equilibrium and in place, SSPH does not. The figures at t = 4 are set by round-off that the scene
#     amplifies: on the unperturbed lattice they moved with the build (DISPH mean |dP|/P 0.00459,
#     0.00500, 0.00517 on three builds), while realisations of the lattice displaced by 1e-6 of the
#     spacing agree closely, so the test runs one realisation (-scene_jitter 1e-6, seed 1).
#     Realisations, seeds 1-8 (scripts/realisations --n 8, every CPU and -sph_simd path alike: the
#     runs are bitwise identical across them), with the number-density H prediction (the default since
#     it replaced the reversed sign; the earlier ensemble, reversed, in brackets):
#       DISPH mean |dP|/P 0.00453 +- 0.00005 (0.00444-0.00460)  [0.00453 +- 0.00004]
#             heavy inside 0.9950 +- 0.0020 (0.9912-0.9975)     [0.9963 +- 0.0007 (0.9952-0.9972)]
#       SSPH  mean |dP|/P 0.0139 +- 0.0001 (0.0138-0.0141)      [0.0139 +- 0.0001]
#             heavy inside 0.9756 +- 0.0031 (0.9705-0.9791)     [0.977 +- 0.0025]
#     The DISPH heavy-inside mean is the peer's 99.55% (one lattice run) and issue 4's 99.5%, but single
#     realisations fall to 0.991 (the two predictors' ensembles differ by 1.7 sigma of their means: the
#     same distribution within what 8 samples resolve). Bounds between the two distributions, outside
#     each one's measured range: DISPH mean |dP|/P <= 0.005 (9 sigma above its mean), heavy inside >=
#     0.99 (below the lowest realisation, 2.5 sigma below the mean), SSPH heavy inside < 0.99 (above its
#     highest, 4.6 sigma above its mean) and mean |dP|/P > 2x DISPH's (measured 3.0x).
#     The realisation the test runs (seed 1): DISPH 0.00460 and 0.9940, SSPH 0.0138 and 0.9705.
#  2. KH sharp interface (options/kh_sharp.opts, one realisation, seed 1): M(t) grows at every quarter
#     time from M(0) ~ 0.042 and M(1.25) >= 0.09, more than twice M(0). Realisations, seeds 1-8:
#     M(1.25) = 0.1022 +- 0.0034 (0.0967-0.1078; reversed H prediction 0.1030 +- 0.0034); the bound is
#     3.6 sigma below the mean and below the lowest realisation (the test's, seed 1: 0.1036). (The unperturbed
#     lattice's value moved by 4% with round-off alone: 0.101 -> 0.097 when the gradient pass was
#     vectorised.) The kernel-interpolated density map is a non-trivial PNG.
#  5. Noh 2-D: plateau within 10% of 16, no particle still falling in behind the shock (deterministic:
#     the same bits on every CPU and path; measured plateau 15.2).
source "$(dirname "$0")/common.sh"
J=(-scene_jitter 1e-6 -scene_seed 1)
quiet "$SPH" -options_file "$ROOT/options/square.opts" "${J[@]}" -output_dir "$W/sq_disph" &
quiet "$SPH" -options_file "$ROOT/options/square.opts" "${J[@]}" -sph_formulation ssph -output_dir "$W/sq_ssph" &
wait_all
$CHECK value "$W/sq_disph" errors.mean_dP_over_P '<=' 0.005
$CHECK value "$W/sq_disph" errors.heavy_inside_fraction '>=' 0.99
$CHECK vs errors.mean_dP_over_P "$W/sq_ssph" '>' 2 "$W/sq_disph"
$CHECK value "$W/sq_ssph" errors.heavy_inside_fraction '<' 0.99
# Reported, not asserted: the mean of |dP|/P over the second half of the run.
for f in disph ssph; do /usr/bin/python3 -c "
import csv; r=[x for x in csv.DictReader(open('$W/sq_$f/timeseries.csv')) if float(x['time']) >= 2]
print('square $f: mean |dP|/P averaged over t in [2, 4]: %.4f (%d samples)' % (sum(float(x['mean_dP_over_P']) for x in r) / len(r), len(r)))"
done

quiet "$SPH" -options_file "$ROOT/options/kh_sharp.opts" "${J[@]}" -output_dir "$W/kh1" &
quiet "$SPH" -options_file "$ROOT/options/noh.opts" -output_dir "$W/noh" &
wait_all
/usr/bin/python3 - "$W/kh1" <<'PY'
import csv, json, sys
d = sys.argv[1]
rows = list(csv.DictReader(open(d + "/timeseries.csv")))
M = [(float(r["time"]), float(r["mode_amplitude"])) for r in rows]
print("M(t):", " ".join("%.2f:%.4f" % m for m in M[::5]))
assert 0.035 < M[0][1] < 0.05, "M(0) = %g" % M[0][1]
quarter = [m for t, m in M if abs(t / 0.25 - round(t / 0.25)) < 1e-6]
assert all(b > a for a, b in zip(quarter, quarter[1:])), "M(t) does not grow: %s" % quarter
final = json.load(open(d + "/summary.json"))["errors"]["mode_amplitude"]
print("KH sharp M(1.25) = %.4f (required >= 0.09; realisations 0.1022 +- 0.0034)" % final)
assert final >= 0.09, "FAIL: M(1.25) = %g < 0.09" % final
PY
/usr/bin/python3 "$ROOT/scripts/plot_scene.py" "$W/kh1" > /dev/null
/usr/bin/python3 - "$W/kh1/map_density.png" <<'PY'
import sys
import matplotlib.image as mpimg
img = mpimg.imread(sys.argv[1])
assert img.shape[0] > 300 and img[..., :3].std() > 0.05, "blank map"
print("density map ok", img.shape)
PY
$CHECK value "$W/noh" errors.plateau_density '>=' 14.4
$CHECK value "$W/noh" errors.plateau_density '<=' 17.6
$CHECK value "$W/noh" errors.penetrating_particles '<=' 0
