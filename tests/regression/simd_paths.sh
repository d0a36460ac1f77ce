#!/usr/bin/env bash
# Issue 27, acceptance 2: the pair-selection paths (-sph_simd none | avx2 | avx512, src/core/simd.cpp) give
# the same neighbour lists and so the same run. 20 steps of Sod 3-D (R = 32) and of the square (128^2)
# on every path this CPU runs against the scalar one: the neighbour number of every particle identical,
# positions, velocities, u, density and H within 1e-12 relative (measured: identical bits). A path the
# CPU lacks (by /proc/cpuinfo) is skipped with a line saying so, and asking for it is refused in one line.
# -sph_simd auto takes the best path the CPU runs, and summary.json names the path that ran.
# Spread (scripts/threshold_spread; docs/spread.md): the test's own initial state | the same displaced by
# up to 1e-6 of the spacing, seeds 1, 2, 3. Every run is the same bits on every CPU and -sph_simd path
# (simd_paths.sh), so these realisations (and 1 vs 2 ranks where compared) are the whole spread.
#   the test is the spread's statement: identical neighbour numbers and fields on every path (max difference 0).
source "$(dirname "$0")/common.sh"
flags=$(grep -m1 '^flags' /proc/cpuinfo || true)
has() { for f in "$@"; do [[ " $flags " == *" $f "* ]] || return 1; done; }
paths=(none)
best=none
if has avx2 fma; then paths+=(avx2); best=avx2; else echo "SKIP avx2: this CPU has no AVX2/FMA"; fi
if has avx512f avx512vl avx512dq avx512bw; then paths+=(avx512); best=avx512; else
  echo "SKIP avx512: this CPU has no AVX-512 (F, VL, DQ, BW)"
fi
"$SPH" -version | grep -q "pair selection: ${paths[*]}\$" ||
  { echo "FAIL: sph -version does not list the paths ${paths[*]}: $("$SPH" -version | tail -1)"; exit 1; }
# A CPU without AVX-512 (so the machine at hand need not be one): -version leaves the path out and
# asking for it is refused in one line naming the option.
SPH_SIMD_DISABLE=avx512 "$SPH" -version | grep -q "pair selection: none\( avx2\)\?\$" ||
  { echo "FAIL: with avx512 disabled, sph -version lists $("$SPH" -version | tail -1)"; exit 1; }
SPH_SIMD_DISABLE=avx512 expect_error "-sph_simd avx512: this CPU does not run it" \
  -options_file "$ROOT/options/sod1d.opts" -sph_simd avx512
SOD=(-options_file "$ROOT/options/sod3d.opts" -scene_resolution 32)
SQ=(-options_file "$ROOT/options/square.opts")
for p in "${paths[@]}" auto; do
  quiet "$SPH" "${SOD[@]}" -ts_max_steps 20 -output_interval 0 -sph_simd "$p" -output_dir "$W/sod_$p" &
  quiet "$SPH" "${SQ[@]}" -ts_max_steps 20 -output_interval 0 -sph_simd "$p" -output_dir "$W/sq_$p"
  wait_all
done
/usr/bin/python3 - "$W" "$best" "${paths[@]}" <<'PY'
import json, sys
import h5py, numpy as np
w, best, paths = sys.argv[1], sys.argv[2], sys.argv[3:]
FIELDS = ["Coordinates", "Velocities", "InternalEnergy", "Density", "SmoothingLength"]
def load(d):
    g = h5py.File(f"{w}/{d}/snapshot_0001.h5", "r")["PartType0"]
    order = np.argsort(g["ParticleIDs"][()])
    return {k: g[k][()][order] for k in FIELDS + ["NumberOfNeighbours"]}
bad = []
for scene in ("sod", "sq"):
    ref = load(f"{scene}_none")
    for p in paths[1:] + ["auto"]:
        ran = json.load(open(f"{w}/{scene}_{p}/summary.json"))["build"]["simd"]
        if ran != (best if p == "auto" else p):
            bad.append(f"{scene} -sph_simd {p}: summary says it ran {ran}")
        run = load(f"{scene}_{p}")
        if not np.array_equal(run["NumberOfNeighbours"], ref["NumberOfNeighbours"]):
            bad.append(f"{scene} {p}: neighbour numbers differ from the scalar path's")
        rel = {k: float(np.abs(run[k] - ref[k]).max() / max(np.abs(ref[k]).max(), 1e-300)) for k in FIELDS}
        print(f"{scene} {p} vs none: neighbours identical ({ref['NumberOfNeighbours'].sum():.0f} in all), "
              + ", ".join(f"{k} {v:.1e}" for k, v in rel.items()))
        bad += [f"{scene} {p}: {k} differs by {v:.2e} relative" for k, v in rel.items() if v > 1e-12]
if bad:
    sys.exit("FAIL: " + "; ".join(bad))
PY
