#!/usr/bin/env bash
# Issue 4, acceptance 3, 7 and 8.
#  3. Gresho 128^2 at the peer settings (options/gresho.opts), one realisation (-scene_jitter 1e-6,
#     seed 1): binned L1(v_phi) <= 0.16, i.e. the peer's 0.152 within 5%. Realisations, seeds 1-8
#     (scripts/realisations --n 8, number-density H prediction): 0.1525 +- 0.0008 (0.1513-0.1535), the
#     peer's value (reversed prediction, 665832b: 0.1523 +- 0.0021, 0.1478-0.1551); the unperturbed
#     lattice gave 0.147 and 0.1505 on two builds. The bound is 4% above the highest realisation.
#  7. With the Cullen-Dehnen, SPHENIX or compression switch: mean alpha < 0.05 in Gresho (Wendland C4,
#     eta 1.6) and in the sinusoidal shear at t = 1 (for SPHENIX the acting coefficient alpha times
#     its Balsara factor); alpha reaches >= alpha_max / 2 at the Sod shock.
#     With the torque correction on, total angular momentum in Gresho drifts < 1e-10 relative over
#     t = 1: in the `padded` variant (the vortex in a periodic box no signal crosses before t = 1;
#     in the unit box the periodic images exert torques once the first sound waves arrive, and L is
#     not an invariant there), with a kernel whose lattice is stable (Wendland C4, eta 1.6: the M4
#     lattice at eta 1.2348 melts from the vortex outwards and the front reaches the boundary).
#     Measured (R = 16): 9e-14 with the directional compression switch and the correction (on 2 ranks
#     here), 2.2e-3 without it (R = 24: 9e-15 and 4.7e-4).
#  8. Sod 3-D (R = 64) with DISPH and with each switch: L1_density <= 0.028.
# `switches.sh gresho` runs items 3 and 7 without the Sod shock, `switches.sh sod` item 8 and the
# alpha at the Sod shock: two ctest tests, so that the two lanes of a two-core machine share them.
# Spread (scripts/threshold_spread; docs/spread.md): the test's own initial state | the same displaced by
# up to 1e-6 of the spacing, seeds 1, 2, 3. Every run is the same bits on every CPU and -sph_simd path
# (simd_paths.sh), so these realisations (and 1 vs 2 ranks where compared) are the whole spread.
#   Gresho L1 (one realisation): see item 3. Sod L1 (item 8), the lattice | seeds 1-3 (<= 0.028, the
#   peers' upper edge): DISPH 0.02785 | 0.02762 to 0.02764, DISPH + CD 0.02775 | 0.02734 to 0.02735,
#   MM 0.02675 | 0.02592 to 0.02596, CD 0.02552 | 0.02508 to 0.02510, SPHENIX 0.02566 | 0.02522 to 0.02524,
#   compression 0.02610 | 0.02564 to 0.02566. DISPH sits 0.5% below the bound on the lattice the test runs:
#   the claim is that of issue 4 (inside the peers' range), not a margin chosen for it; a change that
#   moves DISPH's Sod by 0.5% has changed the scheme and should be looked at. alpha at the shock: 1.32,
#   1.33, 1.60 in every run (>= alpha_max / 2 = 1). Item 7's mean alpha at t = 1 (< 0.05), Gresho | shear:
#   CD 0.0346 | 0.0349 to 0.0357, 0.0074 | 0.0409 to 0.0423; SPHENIX 0.0243 | 0.0232 to 0.0244, 0.0025 |
#   0.0164 to 0.0178; compression 0.0151 | 0.0134 to 0.0148, 0 | 0 (the jittered shear's particle noise
#   wakes the CD switch: 6x its lattice value, still 15% below the bound; the jittered figures from the same
#   runs by hand, as the jittered test stops at the torque item first).
#   The torque item is a claim for the lattice: 2.4e-13 on it (< 1e-10); on the jittered states the
#   correction leaves 1.1e-6 to 3.5e-6 (uncorrected 2.2e-3 in every run), because the jittered exterior is
#   no longer at rest and pairs across the periodic boundary carry torque (L is not an invariant of a
#   periodic box); the pair force itself is central with the correction (Torque unit tests).
source "$(dirname "$0")/common.sh"
part=${1:?usage: switches.sh gresho|sod}
last() { /usr/bin/python3 -c "
import csv,sys; r=list(csv.DictReader(open('$1/timeseries.csv')))[-1]; print(r['$2'])"; }
peak() { /usr/bin/python3 -c "
import csv,sys; print(max(float(r['$2']) for r in csv.DictReader(open('$1/timeseries.csv'))))"; }
if [ "$part" = gresho ]; then
P=(-scene gresho -scene_variant padded -scene_resolution 16 -sph_kernel wendland_c4 -sph_eta 1.6 -ts_max_time 1
   -diagnostics_interval 0.05 -av_switch compression -av_directional)
quiet mpirun_n 2 "$SPH" "${P[@]}" -output_dir "$W/pad_on"
quiet "$SPH" "${P[@]}" -av_torque_correction false -output_dir "$W/pad_off"
ldrift() { /usr/bin/python3 -c "
import csv, json; r=list(csv.DictReader(open('$1/timeseries.csv'))); L0=float(r[0]['angular_momentum'])
final=json.load(open('$1/summary.json'))['conservation']['angular_momentum_rel_drift']  # full precision
print(max([final] + [abs(float(x['angular_momentum']) - L0) / abs(L0) for x in r]))"; }
on=$(ldrift "$W/pad_on"); off=$(ldrift "$W/pad_off")
echo "padded Gresho, t <= 1: max |L - L0|/L0 = $on with the torque correction (2 ranks), $off without"
/usr/bin/python3 -c "import sys; sys.exit(0 if $on < 1e-10 and $off > 1e-8 else 1)" ||
  { echo "FAIL: angular momentum drift $on with the correction (< 1e-10), $off without (> 1e-8)"; exit 1; }
quiet "$SPH" -options_file "$ROOT/options/gresho.opts" -scene_jitter 1e-6 -scene_seed 1 -output_dir "$W/gresho"
$CHECK value "$W/gresho" errors.L1_vphi_binned '<=' 0.16
for sw in cullen_dehnen sphenix compression; do
  col=alpha_mean; [ $sw = sphenix ] && col=alpha_effective_mean
  quiet "$SPH" -scene gresho -av_switch $sw -sph_kernel wendland_c4 -sph_eta 1.6 -ts_max_time 1 -output_dir "$W/g_$sw" &
  quiet "$SPH" -scene shear -av_switch $sw -ts_max_time 1 -output_dir "$W/s_$sw" &
  wait_all
  for s in g s; do
    a=$(last "$W/${s}_$sw" $col)
    echo "$sw $s: $col(t=1) = $a"
    /usr/bin/python3 -c "import sys; sys.exit(0 if $a < 0.05 else 1)" || { echo "FAIL: $col = $a >= 0.05"; exit 1; }
  done
done
exit 0
fi
for opt in "-sph_formulation disph" "-sph_formulation disph -av_switch cullen_dehnen" "-av_switch morris_monaghan" \
           "-av_switch cullen_dehnen" "-av_switch sphenix" "-av_switch compression"; do
  d="$W/sod_$(echo $opt | tr -d ' -')"
  quiet "$SPH" -options_file "$ROOT/options/sod3d.opts" $opt -output_dir "$d" -diagnostics_interval 0.01
  $CHECK value "$d" errors.L1_density '<=' 0.028
  case "$opt" in
    *cullen_dehnen*|*sphenix*|*compression*)
      amax=$(/usr/bin/python3 -c "import json;print(json.load(open('$d/summary.json'))['method']['av_alpha_max'])")
      a=$(peak "$d" alpha_at_shock)
      echo "$opt: max alpha at the shock $a (alpha_max $amax)"
      /usr/bin/python3 -c "import sys; sys.exit(0 if $a >= 0.5 * $amax else 1)" || { echo "FAIL: alpha at shock"; exit 1; } ;;
  esac
done
