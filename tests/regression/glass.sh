#!/usr/bin/env bash
# Issue 35 (part): glass initial conditions. scripts/make_glass relaxes 2-D 32^2 tiles (Wendland C4,
# eta 1.6; seconds) by FIRE (the default) and by damped motion, and runs each at rest for 1000 steps; the
# uniform scene on the FIRE tile, tiled 2 x 2 (64^2), has the tile's density scatter (the tiling is
# seamless); a second make_glass call is a cache hit; every lattice scene is bitwise what it was
# (compare_builds, not here); bad glass input is refused in one line.
# Measured (Zen 5; every run is the same bits on every CPU and SIMD path), seeds 1, 2, 3 (the test runs 1):
#   FIRE tile density scatter 2.0e-4, 3.9e-4, 3.1e-4 (bound 1e-3); the tiled 64^2 box's equals the tile's
#   (bound: within 20%). At rest for 1000 steps, rms v/c: FIRE 1.03e-3, 1.70e-3, 1.72e-3; damped 3.45e-3,
#   2.91e-3, 4.14e-3: FIRE / damped 0.30, 0.58, 0.42 (bound 0.75: FIRE's tile is the quieter one).
source "$(dirname "$0")/common.sh"
MG="$ROOT/scripts/make_glass --sph $SPH --cache $W/glass --ranks 1 --rest-steps 1000"
G=$($MG --dim 2 --n 32 | tail -n 1)
[ -f "$G" ] || { echo "FAIL: make_glass wrote no file"; exit 1; }
GD=$($MG --dim 2 --n 32 --method damped | tail -n 1)
$MG --dim 2 --n 32 > "$W/second.txt" # (not piped into grep -q, which would close the pipe early)
grep -q '^make_glass: cached' "$W/second.txt" || { echo "FAIL: the second make_glass call relaxed again"; exit 1; }
/usr/bin/python3 - "$G" "$GD" <<'PY'
import sys, h5py, math
fire, damped = (dict(h5py.File(f, "r")["Glass"].attrs) for f in sys.argv[1:3])
vf, vd = fire["rest_rms_velocity_over_c"], damped["rest_rms_velocity_over_c"]
print("at rest for 1000 steps: rms v/c %.2e on the FIRE tile, %.2e on the damped one (ratio %.2f); orientational "
      "order %.2f and %.2f" % (vf, vd, vf / vd, fire["orientational_order"], damped["orientational_order"]))
bad = []
if not vf < 0.75 * vd: bad.append("the FIRE tile is not quieter at rest than the damped one (%.2e vs %.2e)" % (vf, vd))
if not all(0 <= g["orientational_order"] <= 1 for g in (fire, damped)): bad.append("orientational order out of [0, 1]")
if fire["method"] != "fire" or damped["method"] != "damped": bad.append("the methods are not recorded")
if bad: sys.exit("FAIL: " + "; ".join(bad))
PY
quiet "$SPH" -scene uniform -dim 2 -scene_resolution 64 -scene_arrangement glass -scene_glass "$G" \
  -sph_kernel wendland_c4 -sph_eta 1.6 -ts_max_steps 1 -output_dir "$W/tiled"
/usr/bin/python3 - "$G" "$W/tiled/snapshot_0000.h5" <<'PY'
import sys, h5py, numpy as np
g = h5py.File(sys.argv[1], "r")["Glass"].attrs
with h5py.File(sys.argv[2], "r") as f:
    rho = f["PartType0/Density"][:]
    n = len(rho)
tile, tiled = float(g["density_scatter"]), float(np.sqrt(np.mean((rho / rho.mean() - 1) ** 2)))
print("glass 32^2: density scatter %.2e, E0 error %.2e; tiled 64^2 (%d particles): %.2e" % (tile, g["e0_error"], n, tiled))
bad = []
if not tile <= 1e-3: bad.append("the tile's density scatter %.2e > 1e-3" % tile)
if n != 64 * 64: bad.append("the tiled box has %d particles, not 4096" % n)
if not abs(tiled / tile - 1) <= 0.2: bad.append("the tiled box's scatter %.2e is not within 20%% of the tile's" % tiled)
if bad: sys.exit("FAIL: " + "; ".join(bad))
PY
# The disorder measure of the time series (issue 32): the code's E0 error of the tiled box equals the
# tile's, which make_glass sums independently with scipy (measured 5.40e-4 both, relative difference
# below 1e-4; bound 1e-3); on the lattice it is round-off (3e-16; bound 1e-12).
quiet "$SPH" -scene uniform -dim 2 -scene_resolution 16 -sph_kernel wendland_c4 -sph_eta 1.6 -ts_max_steps 1 \
  -output_dir "$W/lattice"
/usr/bin/python3 - "$G" "$W/tiled/timeseries.csv" "$W/lattice/timeseries.csv" <<'PY'
import csv, sys, h5py
tile = float(h5py.File(sys.argv[1], "r")["Glass"].attrs["e0_error"])
glass, lattice = (float(list(csv.DictReader(open(f)))[0]["disorder_e0"]) for f in sys.argv[2:4])
print("E0 error: the tile %.4e (make_glass), the tiled box %.4e (the code), the lattice %.1e" % (tile, glass, lattice))
if not abs(glass / tile - 1) <= 1e-3: sys.exit("FAIL: the code's E0 error %.4e is not the tile's %.4e" % (glass, tile))
if not lattice <= 1e-12: sys.exit("FAIL: E0 error %.1e on the lattice" % lattice)
PY
# Rayleigh-Taylor on the tile (its fluid; the wall layers stay on the lattice): the initial density
# keeps the scene's profile rho(y) = 1.5 + 0.5 tanh((y - 1/2) / 0.025) away from the interface and the
# walls (mean |rho / rho(y) - 1| 1.00e-3 on the glass, 1.08e-3 on the lattice: the kernel's own bias;
# bound 2e-3), the fluid's particles are off their sites, the walls' on theirs.
quiet "$SPH" -options_file "$ROOT/options/rt.opts" -scene_arrangement glass -scene_glass "$G" -ts_max_steps 1 \
  -output_dir "$W/rt"
/usr/bin/python3 - "$W/rt/snapshot_0000.h5" <<'PY'
import sys, h5py, numpy as np
with h5py.File(sys.argv[1], "r") as f:
    x, rho = f["PartType0/Coordinates"][:], f["PartType0/Density"][:]
R, y = 64, x[:, 1]
far = (y > 0.1) & (y < 0.9) & (np.abs(y - 0.5) > 0.1)
err = float(np.abs(rho[far] / (1.5 + 0.5 * np.tanh((y[far] - 0.5) / 0.025)) - 1).mean())
site = lambda q: q * R - 0.5 - np.round(q * R - 0.5)  # offset from the nearest cell centre, in spacings
wall, fluid = (y < 0) | (y > 1), (y > 0) & (y < 1)
off_wall, off_fluid = float(np.abs(site(y[wall])).max()), float(np.sqrt((site(y[fluid]) ** 2).mean()))
print("RT on the glass: mean |rho/rho(y) - 1| %.2e; walls off their sites by %.1e, fluid by %.2f spacings rms"
      % (err, off_wall, off_fluid))
bad = []
if not err <= 2e-3: bad.append("the density profile is off by %.2e > 2e-3" % err)
if off_wall != 0: bad.append("the walls moved")
if not off_fluid > 0.1: bad.append("the fluid is still on its lattice")
if bad: sys.exit("FAIL: " + "; ".join(bad))
PY
# Bad input: one line naming the option or file, non-zero exit, nothing written.
/usr/bin/python3 - "$W" <<'PY'
import sys, h5py, numpy as np
w = sys.argv[1]
def write(name, x, dim, box=(1.0, 1.0, 1.0)):
    with h5py.File("%s/%s.h5" % (w, name), "w") as f:
        f.create_group("Header").attrs.update({"BoxSize": np.array(box), "Dimension": np.int32(dim)})
        f.create_dataset("PartType0/Coordinates", data=x)
rng = np.random.default_rng(1)
write("notsquare", rng.random((1000, 3)) * [1, 1, 0], 2)
write("longbox", rng.random((1024, 3)) * [2, 1, 0], 2, (2.0, 1.0, 1.0))
PY
refuse() { # refuse "EXPECTED TEXT" OPTIONS...
  local want=$1; shift
  run_capture -ts_max_steps 1 "$@"
  [ "$rc" -ne 0 ] || { echo "FAIL: accepted $*"; exit 1; }
  [ "$(wc -l < "$W/stderr")" -le 2 ] || { echo "FAIL: more than one error line for $*"; exit 1; }
  grep -q -- "$want" "$W/stderr" || { echo "FAIL: the error for $* does not say '$want'"; exit 1; }
  [ ! -e "$out/snapshot_0000.h5" ] || { echo "FAIL: $* wrote a snapshot"; exit 1; }
}
refuse "needs -scene_glass" -scene uniform -dim 2 -scene_arrangement glass
refuse "a 2-D glass for a 3-D run" -scene uniform -dim 3 -scene_arrangement glass -scene_glass "$G"
refuse "no such file" -scene uniform -dim 2 -scene_arrangement glass -scene_glass "$W/none.h5"
refuse "is not n^2" -scene uniform -dim 2 -scene_arrangement glass -scene_glass "$W/notsquare.h5"
refuse "not a cube" -scene uniform -dim 2 -scene_arrangement glass -scene_glass "$W/longbox.h5"
refuse "places its particles itself" -scene ring -scene_arrangement glass -scene_glass "$G"
refuse "not one of" -scene uniform -dim 2 -scene_arrangement hexagonal
echo "glass: ok"
