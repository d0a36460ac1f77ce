#!/usr/bin/env bash
# -scene_jitter / -scene_seed and scripts/realisations (realisation ensembles of noise-dominated figures):
#  1. the jittered initial condition is the same on 1 and 2 ranks (bitwise), every free particle moved by
#     at most J / resolution per axis with a uniform mean |d| = J / (2 resolution) (within 10%), another
#     seed gives other displacements, and walls keep every particle inside (mirror variant);
#  2. scripts/realisations: three seeds of Gresho 32^2 to t = 0.3 (before the particle noise saturates)
#     differ, and their mean lies within 1e-3 relative of the unperturbed run's binned L1(v_phi).
# Spread (scripts/threshold_spread; docs/spread.md): the test's own initial state | the same displaced by
# up to 1e-6 of the spacing, seeds 1, 2, 3. Every run is the same bits on every CPU and -sph_simd path
# (simd_paths.sh), so these realisations (and 1 vs 2 ranks where compared) are the whole spread.
#   the statistics of the displacements (mean |d| R / J 0.515, uniform 0.5 within 10%) are the generator's,
#   the same on every CPU; the ensemble check compares three seeds with the lattice to 1e-3. (Under
#   scripts/threshold_spread's jitter the reference run j0 is itself displaced by 1e-6, so the displacement
#   check can fail there by construction: it did for seed 2.)
source "$(dirname "$0")/common.sh"
G=(-options_file "$ROOT/options/gresho.opts" -scene_resolution 32)
quiet "$SPH" "${G[@]}" -ts_max_time 0.01 -output_dir "$W/j0" &
quiet "$SPH" "${G[@]}" -ts_max_time 0.01 -scene_jitter 0.01 -scene_seed 3 -output_dir "$W/j1" &
wait_all
quiet mpirun_n 2 "$SPH" "${G[@]}" -ts_max_time 0.01 -scene_jitter 0.01 -scene_seed 3 -output_dir "$W/j2"
quiet "$SPH" "${G[@]}" -ts_max_time 0.01 -scene_jitter 0.01 -scene_seed 4 -output_dir "$W/j4" &
quiet "$SPH" -scene uniform -dim 2 -scene_variant mirror -scene_resolution 16 -scene_jitter 0.25 -ts_max_time 0.01 \
  -output_dir "$W/wall" &
wait_all
/usr/bin/python3 - "$W" <<'PY'
import sys, json, h5py, numpy as np
w = sys.argv[1]
def ic(d):
    g = h5py.File(f"{w}/{d}/snapshot_0000.h5", "r")["PartType0"]
    return g["Coordinates"][()][np.argsort(g["ParticleIDs"][()])][:, :2]
x0, x1, x2, x4 = ic("j0"), ic("j1"), ic("j2"), ic("j4")
assert np.array_equal(x1, x2), "jittered IC differs between 1 and 2 ranks"
d = x1 - x0
d -= np.round(d)  # periodic box of side 1
J = 0.01 / 32
print("jitter: max |d| R / J = %.4f, mean |d| R / J = %.4f (uniform: 1, 0.5)" % (np.abs(d).max() / J, np.abs(d).mean() / J))
assert np.abs(d).max() <= J * (1 + 1e-9) and abs(np.abs(d).mean() / J - 0.5) <= 0.05, "displacements not uniform in [-J, J]"
assert not np.array_equal(x1, x4), "another seed gave the same displacements"
s = json.load(open(f"{w}/j1/summary.json"))
assert s["scene_jitter"] == 0.01 and s["scene_seed"] == 3, "summary lacks scene_jitter/scene_seed"
f = h5py.File(f"{w}/wall/snapshot_0000.h5", "r")
y = f["PartType0/Coordinates"][()][:, 1]
print("mirror walls: y in [%.5f, %.5f] (box [0, 1])" % (y.min(), y.max()))
assert y.min() >= 0 and y.max() <= 1, "a jittered particle left the box"
PY
quiet "$SPH" "${G[@]}" -ts_max_time 0.3 -output_dir "$W/ref"
/usr/bin/python3 "$ROOT/scripts/realisations" --n 3 --key errors.L1_vphi_binned --out "$W/ens" --sph "$SPH" -- \
  "${G[@]}" -ts_max_time 0.3
/usr/bin/python3 - "$W" <<'PY'
import sys, json
w = sys.argv[1]
ref = json.load(open(f"{w}/ref/summary.json"))["errors"]["L1_vphi_binned"]
v = [json.load(open(f"{w}/ens/seed_{k}/summary.json"))["errors"]["L1_vphi_binned"] for k in (1, 2, 3)]
m = sum(v) / 3
print("unperturbed %.6g, realisations %s, mean %.6g" % (ref, " ".join("%.6g" % x for x in v), m))
assert len(set(v)) == 3, "the realisations did not differ"
assert abs(m / ref - 1) <= 1e-3, "the ensemble mean is not near the unperturbed run at t = 0.3"
assert "met by" not in open(f"{w}/ens/realisations.md").read()
PY
