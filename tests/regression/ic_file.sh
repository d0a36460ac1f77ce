#!/usr/bin/env bash
# Initial conditions from file (issue 7, acceptance 2, 4 and 5; issue 3's "readable on a different P"):
# - an IC file written as a SWIFT makeIC.py would runs unchanged with -scene file and reproduces the
#   built-in 3-D Sod scene to round-off;
# - a snapshot written on 2 ranks is read back on 1 and 3 ranks with every particle present once;
# - h5py reads every dataset with the documented names and shapes;
# - the same IC in cgs-like units gives the same particles with the adaptive integrators;
# - bad files give one clear line naming the file, the dataset or the particle, and no output.
# Spread (scripts/threshold_spread; docs/spread.md): the test's own initial state | the same displaced by
# up to 1e-6 of the spacing, seeds 1, 2, 3. Every run is the same bits on every CPU and -sph_simd path
# (simd_paths.sh), so these realisations (and 1 vs 2 ranks where compared) are the whole spread.
#   every comparison here is between two runs of one state (a built-in scene and its own IC file,
#   code vs cgs units, 2 ranks written and 1 or 3 read): 0 on every CPU and path; unit-system runs 1.3e-14
#   (<= 1e-10) and 7.8e-6 (<= 1e-4). (Jittering only the built-in run of course breaks item 1.)
source "$(dirname "$0")/common.sh"
/usr/bin/python3 "$ROOT/scripts/make_ic_sod.py" "$W/ic.h5" --resolution 32 > /dev/null
quiet "$SPH" -scene file -ic "$W/ic.h5" -ts_max_time 0.2 -output_dir "$W/fromfile"
quiet "$SPH" -scene sod -dim 3 -scene_resolution 32 -output_dir "$W/builtin"
$CHECK same "$W/builtin/snapshot_0001.h5" "$W/fromfile/snapshot_0001.h5" 1e-12

# Units (R 16): the same IC in cgs-like units (lengths x 1e10, masses x 2e33, velocities x 1e6, time x 1e4) gives
# the same particles with adaptive integrators, whose absolute tolerances are in the run's scales (a plain
# atol made ARKODE ERK fail at t = 0): PETSc's rk with its basic controller to round-off, ARKODE ERK to
# its tolerance (1e-4).
/usr/bin/python3 "$ROOT/scripts/make_ic_sod.py" "$W/ic16.h5" --resolution 16 > /dev/null
/usr/bin/python3 - "$W/ic16.h5" "$W/ic_cgs.h5" <<'PY'
import shutil, sys
import h5py
shutil.copy(sys.argv[1], sys.argv[2])
L, M, V = 1e10, 2e33, 1e6
with h5py.File(sys.argv[2], "r+") as f:
    f["Header"].attrs["BoxSize"] = f["Header"].attrs["BoxSize"] * L
    for name, s in (("Coordinates", L), ("Velocities", V), ("Masses", M), ("InternalEnergy", V * V),
                    ("SmoothingLength", L)):
        f["PartType0/" + name][...] *= s
PY
for opt in "-ts_type rk -ts_adapt_type basic" "-integrator arkode"; do
  d="$W/units_$(echo $opt | tr -d ' -')"
  quiet "$SPH" -scene file -ic "$W/ic16.h5" -ts_max_time 0.2 $opt -output_dir "$d.code" &
  pid=$!
  quiet "$SPH" -scene file -ic "$W/ic_cgs.h5" -ts_max_time 2000 $opt -output_dir "$d.cgs"
  wait_for $pid
  /usr/bin/python3 - "$d.code/snapshot_0001.h5" "$d.cgs/snapshot_0001.h5" "$opt" <<'PY'
import sys
import h5py
import numpy as np
L, M, V = 1e10, 2e33, 1e6
tol = 1e-10 if "ts_type rk" in sys.argv[3] else 1e-4
a, b = (h5py.File(p, "r")["PartType0"] for p in sys.argv[1:3])
ia, ib = np.argsort(a["ParticleIDs"][...]), np.argsort(b["ParticleIDs"][...])
worst = 0.0
for name, s in (("Coordinates", L), ("Velocities", V), ("Density", M / L**3), ("InternalEnergy", V * V)):
    x, y = a[name][...][ia], b[name][...][ib] / s
    worst = max(worst, np.max(np.abs(x - y)) / np.max(np.abs(x)))
print("%s: code units vs cgs, largest relative difference %.2e (required <= %g)" % (sys.argv[3], worst, tol))
sys.exit(0 if worst <= tol else 1)
PY
done

quiet mpirun_n 2 "$SPH" -scene sod -dim 3 -scene_resolution 32 -ts_max_steps 5 -output_dir "$W/p2"
for n in 1 3; do
  quiet mpirun_n $n "$SPH" -scene file -ic "$W/p2/snapshot_0001.h5" -ts_max_steps 0 -output_dir "$W/read$n" -check_counts
  $CHECK same "$W/p2/snapshot_0001.h5" "$W/read$n/snapshot_0000.h5" 1e-15
done

/usr/bin/python3 - "$W/p2/snapshot_0001.h5" <<'PY'
import sys
import h5py
with h5py.File(sys.argv[1], "r") as f:
    n = int(f["Header"].attrs["NumPart_Total"][0])
    assert f["Header"].attrs["Dimension"] == 3
    assert len(f["Header"].attrs["BoxSize"]) == 3
    for name in ("Coordinates", "Velocities", "Accelerations"):
        assert f["PartType0/" + name].shape == (n, 3), name
    for name in ("Masses", "InternalEnergy", "Density", "SmoothingLength", "Pressure", "ParticleIDs",
                 "KernelSupportRadius", "SoundSpeed"):
        assert f["PartType0/" + name].shape == (n,), name
    assert f["Parameters"].attrs["sph_kernel"] == b"m4" and f["Parameters"].attrs["scene"] == b"sod"
    assert "scene_resolution" in f["RuntimePars"].attrs and "Git Revision" in f["Code"].attrs
print("datasets and shapes ok")
PY

expect_error "no such file" -scene file -ic "$W/missing.h5"
echo "not hdf5" > "$W/text.h5"
expect_error "not an HDF5 file" -scene file -ic "$W/text.h5"
bad() { # copy the IC and modify it with python code operating on f
  cp "$W/ic.h5" "$W/$1.h5"
  /usr/bin/python3 -c "
import h5py, numpy as np
f = h5py.File('$W/$1.h5', 'r+')
$2
f.close()"
}
bad nocoord "del f['PartType0/Coordinates']"
expect_error "PartType0/Coordinates" -scene file -ic "$W/nocoord.h5"
bad nou "del f['PartType0/InternalEnergy']"
expect_error "PartType0/InternalEnergy" -scene file -ic "$W/nou.h5"
bad nanmass "m = f['PartType0/Masses']; a = m[:]; a[123] = np.nan; m[...] = a"
expect_error "particle id 123 has an invalid mass" -scene file -ic "$W/nanmass.h5"
bad negu "e = f['PartType0/InternalEnergy']; a = e[:]; a[4567] = -1.0; e[...] = a"
expect_error "particle id 4567 has an invalid internal energy" -scene file -ic "$W/negu.h5"
bad smallbox "f['Header'].attrs['BoxSize'] = np.array([1.5, 0.5, 0.5])"
expect_error "outside the box" -scene file -ic "$W/smallbox.h5"
bad shortu "a = f['PartType0/InternalEnergy'][:]; del f['PartType0/InternalEnergy']; f['PartType0/InternalEnergy'] = a[:-3]"
expect_error "PartType0/InternalEnergy has 9213 rows, /PartType0/Coordinates 9216" -scene file -ic "$W/shortu.h5"
bad coord2 "a = f['PartType0/Coordinates'][:]; del f['PartType0/Coordinates']; f['PartType0/Coordinates'] = a[:, :2]"
expect_error "PartType0/Coordinates has 2 columns for a 3-D run" -scene file -ic "$W/coord2.h5"
bad dupid "d = f['PartType0/ParticleIDs']; a = d[:]; a[6000] = a[17]; d[...] = a"
expect_error "particle id 17 is used by more than one particle" -scene file -ic "$W/dupid.h5"
set +e  # the same on 2 ranks, where the two copies are read by different ranks
mpiexec --allow-run-as-root --oversubscribe -n 2 "$SPH" -scene file -ic "$W/dupid.h5" -output_dir "$W/dup2" \
  > /dev/null 2> "$W/dup2.err"
rc=$?
set -e
[ $rc -ne 0 ] && [ "$(grep -c '^sph: error: initial condition: particle id 17 is used' "$W/dup2.err")" -eq 1 ] &&
  [ ! -e "$W/dup2" ] || { echo "FAIL: duplicate ids on 2 ranks"; cat "$W/dup2.err"; exit 1; }
echo "file input ok"
