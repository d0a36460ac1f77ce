#!/usr/bin/env bash
# Issue 29, acceptance 1 (part): a real reader loads the snapshots. yt (Debian's python3-yt, which
# scripts/setup installs) opens a 3-D snapshot with its SWIFT frontend: dimensionality and box as the
# header says, every particle, the Density dataset equal to h5py's to 1e-12 (matched by ParticleIDs),
# and a SlicePlot of the SPH-interpolated density written as a PNG with more than one colour in it.
# 1-D and 2-D snapshots: yt 4.1.4 loads them but cannot index them (its particle index takes the
# periodicity of `Dimension` axes and then reads three; IndexError in ParticleBitmap), so they are tried
# and the outcome printed; they are checked like the 3-D one where a yt can index them.
# Spread: none (file contents; the same on every run and CPU).
source "$(dirname "$0")/common.sh"
quiet "$SPH" -options_file "$ROOT/options/sod3d.opts" -scene_resolution 16 -ts_max_steps 3 -output_dir "$W/d3"
quiet "$SPH" -scene sod -dim 2 -scene_resolution 32 -ts_max_steps 3 -output_dir "$W/d2"
quiet "$SPH" -scene sod -dim 1 -scene_resolution 64 -ts_max_steps 3 -output_dir "$W/d1"
/usr/bin/python3 - "$W" <<'PY'
import sys, h5py, numpy as np
import matplotlib
matplotlib.use("Agg")
import yt
yt.set_log_level(40)
w = sys.argv[1]

def check(d):
    path = "%s/d%d/snapshot_0001.h5" % (w, d)
    f = h5py.File(path, "r")
    ds = yt.load(path)
    assert type(ds).__name__ == "SwiftDataset", type(ds).__name__
    assert ds.dimensionality == d, (ds.dimensionality, d)
    box = f["Header"].attrs["BoxSize"]
    assert np.allclose(ds.domain_right_edge.to("code_length").v[:d], box[:d], rtol=1e-14), ds.domain_right_edge
    ad = ds.all_data()
    ids = ad["PartType0", "ParticleIDs"].v.astype(np.int64)
    rho = ad["PartType0", "Density"].v
    n = int(f["Header"].attrs["NumPart_Total"][0])
    assert len(ids) == n, (len(ids), n)
    ref = f["PartType0/Density"][()][np.argsort(f["PartType0/ParticleIDs"][()])]
    got = rho[np.argsort(ids)]
    err = np.max(np.abs(got - ref) / np.abs(ref))
    assert err <= 1e-12, err
    return ds, n, err

ds, n, err = check(3)
png = w + "/slice.png"
yt.SlicePlot(ds, "z", ("gas", "density")).save(png)
img = matplotlib.image.imread(png)
colours = len(np.unique(img.reshape(-1, img.shape[-1]), axis=0))
assert colours > 50, colours
print("yt %s: 3-D Sod loaded (SWIFT frontend), %d particles, density vs h5py %.1e (<= 1e-12), slice PNG with %d colours"
      % (yt.__version__, n, err, colours))
for d in (1, 2):
    try:
        _, n, err = check(d)
        print("yt %s: %d-D Sod loaded, %d particles, density vs h5py %.1e (<= 1e-12)" % (yt.__version__, d, n, err))
    except AssertionError:
        raise
    except Exception as e:
        print("yt %s cannot index the %d-D snapshot: %s: %s" % (yt.__version__, d, type(e).__name__, e))
PY
