#!/usr/bin/env bash
# Issue 32, acceptance 1 (in part): the zero-mean regulariser (-sph_regularise zero_mean,
# sph/regularise.hpp) on a 2-D 32^2 FIRE glass tile (Wendland C4, eta 1.6) and on the lattice.
#  - On the lattice at rest its acceleration is zero to round-off (rms 4.5e-15 with and without it;
#    bound 1e-12): the pairs cancel by symmetry.
#  - It acts, linearly in kappa: on the glass at rest its own acceleration (run minus plain run) at
#    kappa 0.2 is 4x that at 0.05 (measured 4.0000x; bound 4 +- 1%), rms 4.15e-5 at 0.05.
#  - The sheared glass to t = 1 at kappa 20: momentum drift 2-3e-17 (bound 1e-14), energy drift 6.3e-7
#    against 5.5e-7 without it (ratio 1.14; bound 2: its work goes into u, the integrator's error is
#    what is left).
# The shift (-sph_regularise shift, beta 0.05) on the same sheared glass to t = 1: disorder_e0 0.63x that
# without it (glass seeds 1, 2, 3: 0.63, 0.53, 0.59; bound 0.8), momentum no longer exact (1.7e-5, as
# the docs say); on the lattice at rest it moves nothing beyond round-off (bound 1e-14 of the spacing).
# Every run is the same bits on every CPU and SIMD path.
source "$(dirname "$0")/common.sh"
G=$("$ROOT/scripts/make_glass" --sph "$SPH" --cache "$W/glass" --ranks 1 --dim 2 --n 32 | tail -n 1)
U=(-scene uniform -dim 2 -scene_resolution 32 -sph_kernel wendland_c4 -sph_eta 1.6 -ts_max_steps 1 -ts_max_time 1e9)
quiet "$SPH" "${U[@]}" -sph_regularise zero_mean -sph_regularise_strength 1 -output_dir "$W/lat"
for k in 0 0.05 0.2; do
  reg=(-sph_regularise zero_mean -sph_regularise_strength $k); [ $k = 0 ] && reg=()
  quiet "$SPH" "${U[@]}" -scene_arrangement glass -scene_glass "$G" "${reg[@]}" -output_dir "$W/g$k"
done
S=(-scene shear -dim 2 -scene_resolution 32 -scene_arrangement glass -scene_glass "$G" -ts_max_time 1)
quiet "$SPH" "${S[@]}" -output_dir "$W/shear0" &
quiet "$SPH" "${S[@]}" -sph_regularise zero_mean -sph_regularise_strength 20 -output_dir "$W/shear20" &
quiet "$SPH" "${S[@]}" -sph_regularise shift -sph_regularise_strength 0.05 -output_dir "$W/shift" &
quiet "$SPH" "${U[@]}" -ts_max_steps 5 -sph_regularise shift -sph_regularise_strength 0.05 -output_dir "$W/latshift" &
wait_all
/usr/bin/python3 - "$W" <<'PY'
import json, sys, h5py, numpy as np
w = sys.argv[1]
acc = lambda d: h5py.File("%s/%s/snapshot_0000.h5" % (w, d), "r")["PartType0/Accelerations"][:]
rms = lambda a: float(np.sqrt((a * a).sum(axis=1).mean()))
lat, g0, g1, g2 = rms(acc("lat")), acc("g0"), acc("g0.05"), acc("g0.2")
ratio = rms(g2 - g0) / rms(g1 - g0)
c0, c20 = (json.load(open("%s/%s/summary.json" % (w, d)))["conservation"] for d in ("shear0", "shear20"))
print("lattice at rest: rms a %.1e; glass: the regulariser's own rms a %.2e at kappa 0.05, x%.4f at 0.2; sheared glass "
      "at kappa 20: momentum drift %.1e, energy drift %.2e (plain %.2e)" % (lat, rms(g1 - g0), ratio,
      c20["momentum_abs_drift"], c20["energy_rel_drift"], c0["energy_rel_drift"]))
bad = []
if not lat <= 1e-12: bad.append("acceleration %.1e on the lattice at rest" % lat)
if not abs(ratio / 4 - 1) <= 0.01: bad.append("not linear in kappa (x%.4f, not 4)" % ratio)
if not rms(g1 - g0) > 0: bad.append("no effect")
if not c20["momentum_abs_drift"] <= 1e-14: bad.append("momentum drift %.1e" % c20["momentum_abs_drift"])
if not c20["energy_rel_drift"] <= 2 * c0["energy_rel_drift"]: bad.append("energy drift %.2e" % c20["energy_rel_drift"])
import csv
e0 = lambda d: float(list(csv.DictReader(open("%s/%s/timeseries.csv" % (w, d))))[-1]["disorder_e0"])
shift_ratio = e0("shift") / e0("shear0")
with h5py.File("%s/latshift/snapshot_0001.h5" % w, "r") as f:
    x = f["PartType0/Coordinates"][:, :2] * 32 - 0.5
moved = float(np.abs(x - np.round(x)).max())
print("shift: disorder_e0 at t = 1 %.2fx that without it; on the lattice at rest the largest move %.1e spacings"
      % (shift_ratio, moved))
if not shift_ratio <= 0.8: bad.append("the shift leaves the disorder at %.2fx" % shift_ratio)
if not moved <= 1e-14: bad.append("the shift moved lattice particles at rest by %.1e spacings" % moved)
if bad: sys.exit("FAIL: " + "; ".join(bad))
PY
