#!/usr/bin/env bash
# Issue 29, acceptance 1: a real reader loads the snapshots. yt (Debian's python3-yt, which scripts/setup
# installs) opens a 1-D, 2-D and 3-D Sod snapshot with its SWIFT frontend: dimensionality and box as the
# header says, every particle, the Density dataset equal to h5py's to 1e-12 (matched by ParticleIDs).
# 3-D: a SlicePlot of the SPH-interpolated density written as a PNG with more than 50 colours in it.
# 1-D and 2-D: a mass-weighted density profile along x (16 bins) as a PNG, each bin equal to the same
# sums done from h5py to 1e-12. yt 4.1.4 cannot index a 1-D or 2-D SWIFT file as it loads it (its SWIFT
# frontend makes a periodicity of `Dimension` entries, its particle index reads three: IndexError in
# ParticleBitmap), so those two are indexed after yt's own `ds.force_periodicity()`.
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


def colours(png):
    img = matplotlib.image.imread(png)
    return len(np.unique(img.reshape(-1, img.shape[-1]), axis=0))


def check(d):
    path = "%s/d%d/snapshot_0001.h5" % (w, d)
    f = h5py.File(path, "r")
    ds = yt.load(path)
    assert type(ds).__name__ == "SwiftDataset", type(ds).__name__
    assert ds.dimensionality == d, (ds.dimensionality, d)
    if d < 3:
        # yt 4.1.4's SWIFT frontend gives a periodicity of `Dimension` entries and its particle index
        # reads three (IndexError in ParticleBitmap); forcing all three periodic is yt's own override.
        ds.force_periodicity()
    box = f["Header"].attrs["BoxSize"]
    assert np.allclose(ds.domain_right_edge.to("code_length").v[:d], box[:d], rtol=1e-14), ds.domain_right_edge
    ad = ds.all_data()
    ids = ad["PartType0", "ParticleIDs"].v.astype(np.int64)
    rho = ad["PartType0", "Density"].v
    n = int(f["Header"].attrs["NumPart_Total"][0])
    assert len(ids) == n, (len(ids), n)
    order = np.argsort(f["PartType0/ParticleIDs"][()])
    ref = f["PartType0/Density"][()][order]
    got = rho[np.argsort(ids)]
    err = np.max(np.abs(got - ref) / np.abs(ref))
    assert err <= 1e-12, err
    return ds, f, n, err


ds, _, n, err = check(3)
png = w + "/slice.png"
yt.SlicePlot(ds, "z", ("gas", "density")).save(png)
c = colours(png)
assert c > 50, c
print("yt %s: 3-D Sod loaded (SWIFT frontend), %d particles, density vs h5py %.1e (<= 1e-12), slice PNG with %d colours"
      % (yt.__version__, n, err, c))
for d in (1, 2):
    ds, f, n, err = check(d)
    # A mass-weighted density profile along x, checked bin by bin against the same sums from h5py.
    field = ("PartType0", "Density")
    plot = yt.ProfilePlot(ds.all_data(), ("PartType0", "particle_position_x"), [field],
                          weight_field=("PartType0", "particle_mass"), n_bins=16, x_log=False,
                          y_log={field: False})
    png = plot.save("%s/profile_%dd.png" % (w, d))[0]
    prof = plot.profiles[0]
    edges = prof.x_bins.to("code_length").v
    x = f["PartType0/Coordinates"][:, 0]
    m = f["PartType0/Masses"][()]
    r = f["PartType0/Density"][()]
    k = np.clip(np.digitize(x, edges) - 1, 0, len(edges) - 2)
    ref = np.bincount(k, m * r, len(edges) - 1) / np.bincount(k, m, len(edges) - 1)
    perr = np.max(np.abs(prof[field].v - ref) / ref)
    assert perr <= 1e-12, perr
    c = colours(png)
    assert c > 50, c
    print("yt %s: %d-D Sod loaded, %d particles, density vs h5py %.1e, x-profile of 16 bins vs h5py %.1e "
          "(<= 1e-12), PNG with %d colours" % (yt.__version__, d, n, err, perr, c))
PY
