#!/usr/bin/env bash
# Issue 4, acceptance 3, 7 and 8.
#  3. Gresho 128^2 at the peer settings (options/gresho.opts), one realisation (-scene_jitter 1e-6,
#     seed 1): binned L1(v_phi) <= 0.16, i.e. the peer's 0.152 within 5%. Realisations, seeds 1-8
#     (scripts/realisations --n 8, commit 665832b): 0.1523 +- 0.0021 (0.1478-0.1551), the peer's value;
#     the unperturbed lattice gave 0.147 and 0.1505 on two builds. The bound is 3.6 sigma above the mean.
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
