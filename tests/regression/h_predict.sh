#!/usr/bin/env bash
# -sph_h_predict (the support-radius guess each evaluation starts the density pass's Newton check from):
#  1. it is only the starting point: at -sph_h_tolerance 1e-8 the three predictions give the same
#     particles after the Sod 3-D run (R = 32, t = 0.2): H and density to 1e-6, velocities to 1e-5
#     relative (measured 2e-8 / 1.4e-8 / 3e-7);
#  2. the number-density prediction (dH/dt = +H div v / d, the default) sends far fewer particles down
#     the robust per-particle path than `reversed`, the opposite sign (this code's first default) (timing.density_redo_fraction, default
#     tolerance): Gresho 64^2 to t = 0.3 0.11 vs 0.79 (asserted <= 1/4), Sod 3-D R = 32 0.26 vs 0.57
#     (the shock's onset is not predictable from the last div v; asserted <= 0.6).
# Spread (scripts/threshold_spread; docs/spread.md): the test's own initial state | the same displaced by
# up to 1e-6 of the spacing, seeds 1, 2, 3. Every run is the same bits on every CPU and -sph_simd path
# (simd_paths.sh), so these realisations (and 1 vs 2 ranks where compared) are the whole spread.
#   item 1 at tolerance 1e-8: H 1.4e-8 to 2.0e-8, density 1.2e-8 to 1.9e-8, velocity 2.7e-7 to 3.8e-7,
#   position 3.3e-9 to 4.8e-9 over all runs (bounds 1e-6, 1e-5, 1e-6); item 2: Gresho redo ratio
#   0.134 | 0.128 0.127 0.128 (<= 0.25), Sod 0.450 in every run (<= 0.6), Sod L1 0.026314 against the
#   reversed prediction's 0.026311 in every run (<= 1.01 x: the prediction leaves the answer as it is).
source "$(dirname "$0")/common.sh"
S=(-options_file "$ROOT/options/sod3d.opts" -scene_resolution 32 -sph_h_tolerance 1e-8)
quiet "$SPH" "${S[@]}" -sph_h_predict reversed -output_dir "$W/t_reversed" &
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
quiet "$SPH" -options_file "$ROOT/options/sod3d.opts" -scene_resolution 32 -sph_h_predict reversed -output_dir "$W/s_rev" &
quiet "$SPH" -options_file "$ROOT/options/sod3d.opts" -scene_resolution 32 -sph_h_predict number_density -output_dir "$W/s_nd" &
wait_all
quiet "$SPH" "${G[@]}" -sph_h_predict reversed -output_dir "$W/g_rev" &
quiet "$SPH" "${G[@]}" -sph_h_predict number_density -output_dir "$W/g_nd" &
wait_all
for sb in s:0.6 g:0.25; do
  s=${sb%:*} b=${sb#*:}
  r=$(redo "$W/${s}_rev"); n=$(redo "$W/${s}_nd")
  echo "$s: density_redo_fraction reversed $r, number_density $n (required <= $b x)"
  /usr/bin/python3 -c "import sys; sys.exit(0 if $n <= $b * $r else 1)" ||
    { echo "FAIL: number_density redo fraction $n > $b x reversed's $r"; exit 1; }
done
$CHECK vs errors.L1_density "$W/s_nd" '<=' 1.01 "$W/s_rev"
