#!/usr/bin/env bash
# -sph_h_predict (the support-radius guess each evaluation starts the density pass's Newton check from):
#  1. it is only the starting point: at -sph_h_tolerance 1e-8 the three predictions give the same
#     particles after the Sod 3-D run (R = 32, t = 0.2): H and density to 1e-6, velocities to 1e-5
#     relative (measured 2e-8 / 1.4e-8 / 3e-7);
#  2. the number-density prediction (dH/dt = +H div v / d) sends far fewer particles down the robust
#     per-particle path than the historical `reversed` default (timing.density_redo_fraction, default
#     tolerance): Gresho 64^2 to t = 0.3 0.11 vs 0.79 (asserted <= 1/4), Sod 3-D R = 32 0.26 vs 0.57
#     (the shock's onset is not predictable from the last div v; asserted <= 0.6).
source "$(dirname "$0")/common.sh"
S=(-options_file "$ROOT/options/sod3d.opts" -scene_resolution 32 -sph_h_tolerance 1e-8)
quiet "$SPH" "${S[@]}" -output_dir "$W/t_reversed" &
quiet "$SPH" "${S[@]}" -sph_h_predict number_density -output_dir "$W/t_nd" &
wait_all
quiet "$SPH" "${S[@]}" -sph_h_predict none -output_dir "$W/t_none"
/usr/bin/python3 - "$W" <<'PY'
import sys, h5py, numpy as np
w = sys.argv[1]
def load(d):
    g = h5py.File(f"{w}/{d}/snapshot_0001.h5", "r")["PartType0"]
    o = np.argsort(g["ParticleIDs"][()])
    return {k: g[k][()][o] for k in ("KernelSupportRadius", "Density", "Velocities", "Coordinates")}
a = load("t_reversed")
bound = {"KernelSupportRadius": 1e-6, "Density": 1e-6, "Velocities": 1e-5, "Coordinates": 1e-6}
for d in ("t_nd", "t_none"):
    b = load(d)
    for k, tol in bound.items():
        e = float(np.max(np.abs(a[k] - b[k])) / np.max(np.abs(a[k])))
        print(f"{d} vs reversed, tolerance 1e-8: max |d {k}| / max |{k}| = {e:.2e} (<= {tol:g})")
        assert e <= tol, f"{k} differs by {e:.2e} between predictions at a tight tolerance"
PY
redo() { /usr/bin/python3 -c "import json; print(json.load(open('$1/summary.json'))['timing']['density_redo_fraction'])"; }
G=(-options_file "$ROOT/options/gresho.opts" -scene_resolution 64 -ts_max_time 0.3)
quiet "$SPH" -options_file "$ROOT/options/sod3d.opts" -scene_resolution 32 -output_dir "$W/s_rev" &
quiet "$SPH" -options_file "$ROOT/options/sod3d.opts" -scene_resolution 32 -sph_h_predict number_density -output_dir "$W/s_nd" &
wait_all
quiet "$SPH" "${G[@]}" -output_dir "$W/g_rev" &
quiet "$SPH" "${G[@]}" -sph_h_predict number_density -output_dir "$W/g_nd" &
wait_all
for sb in s:0.6 g:0.25; do
  s=${sb%:*} b=${sb#*:}
  r=$(redo "$W/${s}_rev"); n=$(redo "$W/${s}_nd")
  echo "$s: density_redo_fraction reversed $r, number_density $n (required <= $b x)"
  /usr/bin/python3 -c "import sys; sys.exit(0 if $n <= $b * $r else 1)" ||
    { echo "FAIL: number_density redo fraction $n > $b x reversed's $r"; exit 1; }
done
$CHECK value "$W/s_nd" errors.L1_density '<=' 0.0265
