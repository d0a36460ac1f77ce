#!/usr/bin/env bash
# Restart and snapshot files (issue 7, acceptance 1, 3 and 5):
# - Sod 3-D (R = 32, kdk) run to step 2k continuously, and to step k then restarted and continued to
#   2k: x, v and u agree bitwise on the same rank count (1 and 2 ranks), to 1e-12 when the restart
#   uses another rank count (1 <-> 2); the same with the Cullen-Dehnen switch (alpha restored),
#   from a snapshot written by -output_interval, from a wall-clock checkpoint (the last two kept)
#   and from a single-precision gzip-compressed snapshot;
# - every .xmf (per snapshot and the run's time series) is valid XML whose datasets exist with
#   the stated shape and type;
# - bad restarts: a missing file, a file that is not HDF5, an IC file (not restartable), a
#   snapshot of another dimension and an end time the snapshot has reached each give one clear line
#   and write nothing.
# Spread (scripts/threshold_spread; docs/spread.md): the test's own initial state | the same displaced by
# up to 1e-6 of the spacing, seeds 1, 2, 3. Every run is the same bits on every CPU and -sph_simd path
# (simd_paths.sh), so these realisations (and 1 vs 2 ranks where compared) are the whole spread.
#   restarts on the same rank count: 0 in every run (bitwise); across rank counts velocity 4.3e-13 |
#   2.9e-13 to 5.9e-13 (1e-12; the closest bound in the suite, the halo's summation order over 10 steps);
#   single precision 2.8e-8 | 5.9e-8 (< 1e-6).
source "$(dirname "$0")/common.sh"
K=30
SOD="-scene sod -dim 3 -scene_resolution 32 -ts_max_time 0.5"
for n in 1 2; do
  quiet mpirun_n $n "$SPH" $SOD -ts_max_steps $((2 * K)) -output_dir "$W/full$n"
  quiet mpirun_n $n "$SPH" $SOD -ts_max_steps $K -output_dir "$W/half$n"
done
for n in 1 2; do
  for m in 1 2; do
    quiet mpirun_n $m "$SPH" -restart "$W/half$n/snapshot_0001.h5" -ts_max_steps $((2 * K)) -output_dir "$W/r$n$m"
    grep -q "at t = .*, step $K " "$W/last.log" || { echo "FAIL: restart did not resume at step $K"; exit 1; }
    tol=1e-12
    [ $n = $m ] && tol=0
    $CHECK same "$W/full$n/snapshot_0001.h5" "$W/r$n$m/snapshot_0002.h5" $tol
  done
done
$CHECK value "$W/r12/summary.json" steps == $((2 * K))

# Cullen-Dehnen (alpha is state), snapshots at output times, restart from the middle one.
CD="-scene sod -dim 3 -scene_resolution 32 -av_switch cullen_dehnen -output_interval 0.05"
quiet mpirun_n 2 "$SPH" $CD -output_dir "$W/cd"
quiet mpirun_n 2 "$SPH" -restart "$W/cd/snapshot_0002.h5" -output_dir "$W/cd_r2"
$CHECK same "$W/cd/snapshot_0004.h5" "$W/cd_r2/snapshot_0004.h5" 0
quiet "$SPH" -restart "$W/cd/snapshot_0002.h5" -output_dir "$W/cd_r1"
$CHECK same "$W/cd/snapshot_0004.h5" "$W/cd_r1/snapshot_0004.h5" 1e-12

# Restart in place: the time series keeps its rows up to the restart time, then continues.
cp -r "$W/cd" "$W/cd_inplace"
quiet mpirun_n 2 "$SPH" -restart "$W/cd_inplace/snapshot_0002.h5"  -output_dir "$W/cd_inplace"
cmp "$W/cd/timeseries.csv" "$W/cd_inplace/timeseries.csv" || { echo "FAIL: time series differs after restart in place"; exit 1; }

# Wall-clock checkpoints: one per step here, the last two kept; the latest resumes exactly.
quiet "$SPH" $SOD -ts_max_steps 20 -checkpoint_interval 1e-9 -output_dir "$W/ck"
ls "$W/ck" | grep -c '^checkpoint_step.*\.h5$' | grep -qx 2 || { echo "FAIL: expected two checkpoints"; ls "$W/ck"; exit 1; }
[ -e "$W/ck/checkpoint_step00000019.h5" ] && [ -e "$W/ck/checkpoint_step00000018.h5" ] || { echo "FAIL: not the last two"; exit 1; }
quiet "$SPH" -restart "$W/ck/checkpoint_step00000019.h5" -output_dir "$W/ck_r"
$CHECK same "$W/ck/snapshot_0001.h5" "$W/ck_r/snapshot_0001.h5" 0

# Stopping early: -wall_time_limit (here shorter than the run) and SIGUSR1 (sent to mpiexec, which
# forwards it to every rank) stop at the end of a step with a checkpoint, exit 0, name it in
# summary.json; the restart (without the limit) ends bitwise where the uninterrupted run does. The
# limit is half the uninterrupted run's wall time, so the stop falls inside the run on any machine.
wl=$(/usr/bin/python3 -c "import json; print('%.2g' % (0.5 * json.load(open('$W/full1/summary.json'))['wall_seconds']))")
quiet "$SPH" $SOD -ts_max_steps $((2 * K)) -wall_time_limit "$wl" -output_dir "$W/wl"
grep -q "^stopped at t = .* (-wall_time_limit $wl s): continue with -restart $W/wl/checkpoint_step" "$W/last.log" ||
  { echo "FAIL: no wall-limit stop"; cat "$W/last.log"; exit 1; }
ck=$(/usr/bin/python3 -c "import json; s=json.load(open('$W/wl/summary.json'))['stopped']; print(s['restart'])")
quiet "$SPH" -restart "$ck" -wall_time_limit 0 -output_dir "$W/wl"
$CHECK same "$W/full1/snapshot_0001.h5" "$W/wl/snapshot_0001.h5" 0
(mpirun_n 2 "$SPH" $SOD -ts_max_steps $((2 * K)) -progress_interval 0 -output_dir "$W/sig" > "$W/sig.log" 2>&1) &
sig=$!
for _ in $(seq 600); do grep -q " step 3 " "$W/sig.log" 2> /dev/null && break; sleep 0.05; done
kill -USR1 "$(pgrep -P $sig mpiexec || echo $sig)"
wait $sig || { echo "FAIL: the signalled run exited non-zero"; cat "$W/sig.log"; exit 1; }
grep -q "^stopped at t = .* (SIGUSR1): continue with -restart" "$W/sig.log" ||
  { echo "FAIL: no SIGUSR1 stop"; cat "$W/sig.log"; exit 1; }
ck=$(/usr/bin/python3 -c "import json; s=json.load(open('$W/sig/summary.json'))['stopped']; print(s['restart'])")
quiet mpirun_n 2 "$SPH" -restart "$ck" -output_dir "$W/sig"
$CHECK same "$W/full2/snapshot_0001.h5" "$W/sig/snapshot_0001.h5" 0
echo "early stops ok: $(grep -o 'step [0-9]* (SIGUSR1)' "$W/sig.log")"

# Single precision, compressed snapshots still restart exactly (double restart copies).
quiet "$SPH" $SOD -ts_max_steps $((2 * K)) -output_precision single -output_compression 4 -output_dir "$W/sp_full"
quiet "$SPH" $SOD -ts_max_steps $K -output_precision single -output_compression 4 -output_dir "$W/sp_half"
quiet "$SPH" -restart "$W/sp_half/snapshot_0001.h5" -ts_max_steps $((2 * K)) -output_dir "$W/sp_r"
$CHECK same "$W/sp_full/snapshot_0001.h5" "$W/sp_r/snapshot_0002.h5" 0
/usr/bin/python3 - "$W/sp_full/snapshot_0001.h5" "$W/full1/snapshot_0001.h5" <<'PY'
import sys
import h5py
import numpy as np
with h5py.File(sys.argv[1], "r") as s, h5py.File(sys.argv[2], "r") as d:
    rho_s, rho_d = s["PartType0/Density"], d["PartType0/Density"]
    assert rho_s.dtype == np.float32 and rho_d.dtype == np.float64
    assert rho_s.compression == "gzip" and rho_s.chunks is not None
    err = np.abs(rho_s[:] - rho_d[:]).max() / np.abs(rho_d[:]).max()
    assert err < 1e-6, err
    assert s["RestartState/Particles/coordinates"].dtype == np.float64
print("single precision + gzip snapshot ok: density agrees to %.1e" % err)
PY

$CHECK xdmf "$W"/cd/snapshot_000?.xmf "$W/cd/snapshots.xmf" "$W"/sp_full/*.xmf "$W"/full2/*.xmf
/usr/bin/python3 - "$W/cd/snapshots.xmf" <<'PY'
import sys
import xml.etree.ElementTree as ET
g = ET.parse(sys.argv[1]).getroot().find("Domain/Grid")
assert g.get("CollectionType") == "Temporal"
t = [float(x.find("Time").get("Value")) for x in g.findall("Grid")]
assert len(t) == 5 and all(a < b for a, b in zip(t, t[1:])), t
print("time series xmf: %d snapshots, t = %s" % (len(t), t))
PY

expect_error "no such file" -restart "$W/missing.h5"
echo "not hdf5" > "$W/text.h5"
expect_error "not an HDF5 file" -restart "$W/text.h5"
/usr/bin/python3 "$ROOT/scripts/make_ic_sod.py" "$W/ic.h5" --resolution 16 > /dev/null
expect_error "not a restartable snapshot" -restart "$W/ic.h5"
expect_error "holds a 3-D run, but -dim is 2" -restart "$W/half1/snapshot_0001.h5" -dim 2
# An end time at or before the snapshot's (t = 0.1): one line, and the run's directory, where the restart
# would write, is left as it was (it used to rewrite snapshot 3 and the summary with the earlier state).
before=$(cd "$W/cd" && md5sum $(ls) | md5sum)
set +e
"$SPH" -restart "$W/cd/snapshot_0002.h5" -ts_max_time 0.1 > "$W/stdout" 2> "$W/stderr"
rc=$?
set -e
echo "restart to an end time already reached -> exit $rc: $(cat "$W/stderr")"
one_line_error "-ts_max_time 0.1: the restart snapshot .* is at t = 0.1"
[ "$(cd "$W/cd" && md5sum $(ls) | md5sum)" = "$before" ] || { echo "FAIL: the run's directory changed"; exit 1; }


# Pictures: the kernel-interpolated map reproduces the two Sod states of the initial snapshot
# (not a scatter plot: a smooth field on the grid), and scripts/movie makes one frame per snapshot.
/usr/bin/python3 - "$W/cd/snapshot_0000.h5" <<'PY'
import sys
import numpy as np
import sphio
s = sphio.load(sys.argv[1])
img, ext = sphio.interpolate_map(s, "Density", 200)
x = ext[0] + (np.arange(img.shape[1]) + 0.5) / img.shape[1] * (ext[1] - ext[0])
left, right = img[:, (x > 0.1) & (x < 0.4)], img[:, (x > 1.1) & (x < 1.4)]
print("map: left %.5f (std %.1e), right %.5f (std %.1e)" % (left.mean(), left.std(), right.mean(), right.std()))
assert abs(left.mean() - 1) < 0.01 and left.std() < 0.01, "left state"
assert abs(right.mean() - 0.125) < 0.00125 and right.std() < 0.0025, "right state"
PY
/usr/bin/python3 "$ROOT/scripts/movie" "$W/cd" --npix 64 > /dev/null
[ "$(ls "$W/cd/movie" | grep -c '^frame_.*\.png$')" = 5 ] || { echo "FAIL: expected 5 movie frames"; exit 1; }
/usr/bin/python3 "$ROOT/scripts/plot_scene.py" "$W/cd" --npix 64 > /dev/null
for f in movie/frame_0004.png map_density.png timeseries.png profiles.png; do
  [ -s "$W/cd/$f" ] || { echo "FAIL: $f not written"; exit 1; }
done
echo "pictures ok"
# Imaeda-Inutsuka with the compression lambda mode: V (ParticleVelocities) and the first solve's
# lambda_i (from div u, curl u, c of the last evaluation) come back from the restart data.
G=(-options_file "$ROOT/options/gresho.opts" -scene_resolution 32 -velocity_separation ii -ii_lambda_mode compression)
quiet "$SPH" "${G[@]}" -ts_max_steps 20 -output_dir "$W/ii_full" &
quiet "$SPH" "${G[@]}" -ts_max_steps 10 -output_dir "$W/ii_half" &
wait_all
quiet "$SPH" -restart "$W/ii_half/snapshot_0001.h5" -ts_max_steps 20 -output_dir "$W/ii_r"
$CHECK same "$W/ii_full/snapshot_0001.h5" "$W/ii_r/snapshot_0002.h5" 0
echo "restart ok"
