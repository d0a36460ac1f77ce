#!/usr/bin/env bash
# Issue 29, acceptance 3: the same Sod IC (R 16) written once in code units (no /Units: 1 cm, 1 g, 1 s)
# and once in kpc, 1e10 solar masses and Gyr (its /Units say so) runs to the same physical state: after
# 20 kdk steps (the CFL, energy and force bounds are all covariant under a change of units) the
# positions, velocities, internal energies, densities and pressures converted to cgs with each file's
# own conversion factors agree to 1e-10 relative, and the second run's /Units carry the IC's units.
# -units_length_cgs etc. override the IC's (checked on the declared factor; the numbers stay the code's).
# The named systems: -units astro declares kpc, 1e10 Msun and kpc/(km/s), -units si m, kg and s, and a
# -units_*_cgs given with it changes that factor alone (read with the sphio package).
# Spread: measured agreement 1.8e-14 at most (velocities; round-off of the rescaled numbers), the same on
# every CPU and path; the bound is the issue's 1e-10.
source "$(dirname "$0")/common.sh"
/usr/bin/python3 "$ROOT/scripts/make_ic_sod.py" "$W/code.h5" --resolution 16 > /dev/null
/usr/bin/python3 - "$W/code.h5" "$W/astro.h5" <<'PY'
import shutil, sys, h5py, numpy as np
L, M, T = 3.0856775814913673e21, 1.98841e43, 3.15576e16  # kpc, 1e10 Msun, Gyr in cgs
V = L / T
shutil.copy(sys.argv[1], sys.argv[2])
with h5py.File(sys.argv[2], "r+") as f:
    if "Units" in f:
        del f["Units"]
    u = f.create_group("Units")
    for k, v in (("Unit length in cgs (U_L)", L), ("Unit mass in cgs (U_M)", M), ("Unit time in cgs (U_t)", T),
                 ("Unit current in cgs (U_I)", 1.0), ("Unit temperature in cgs (U_T)", 1.0)):
        u.attrs[k] = np.array([v])
    f["Header"].attrs["BoxSize"] = f["Header"].attrs["BoxSize"] / L
    for name, s in (("Coordinates", L), ("Velocities", V), ("Masses", M), ("InternalEnergy", V * V),
                    ("SmoothingLength", L)):
        if name in f["PartType0"]:
            f["PartType0/" + name][...] /= s
PY
T=3.15576e16
quiet "$SPH" -scene file -ic "$W/code.h5" -ts_max_steps 20 -ts_max_time 1 -output_dir "$W/rc" &
quiet "$SPH" -scene file -ic "$W/astro.h5" -ts_max_steps 20 -ts_max_time $(/usr/bin/python3 -c "print(1 / $T)") \
  -output_dir "$W/ra" &
quiet "$SPH" -scene file -ic "$W/astro.h5" -ts_max_steps 1 -units_length_cgs 2 -output_dir "$W/ro" &
quiet "$SPH" -scene sod -dim 1 -scene_resolution 16 -ts_max_steps 1 -units astro -output_dir "$W/pa" &
quiet "$SPH" -scene sod -dim 1 -scene_resolution 16 -ts_max_steps 1 -units si -units_time_cgs 2 -output_dir "$W/ps" &
wait_all
/usr/bin/python3 - "$W" <<'PY'
import sys, numpy as np, sphio
w = sys.argv[1]
kpc = 3.0856775814913673e21
for d, want in (("pa", (kpc, 1.98841e43, kpc / 1e5)), ("ps", (100.0, 1000.0, 2.0))):
    s = sphio.Run(w + "/" + d)[-1]
    got = (s.units.length, s.units.mass, s.units.time)
    print("%s: Units %s cm, g, s; Velocities' factor %.6g" % (d, got, s.factor("Velocities")))
    assert np.allclose(got, want, rtol=1e-15, atol=0), (got, want)
    assert abs(s.factor("Velocities") / (want[0] / want[2]) - 1) < 1e-15
PY
/usr/bin/python3 - "$W" <<'PY'
import sys, h5py, numpy as np
w = sys.argv[1]
key = "Conversion factor to CGS (not including cosmological corrections)"
a, c = h5py.File(w + "/ra/snapshot_0001.h5", "r"), h5py.File(w + "/rc/snapshot_0001.h5", "r")
worst = 0.0
for name in ("Coordinates", "Velocities", "InternalEnergy", "Density", "Pressure"):
    da, dc = a["PartType0/" + name], c["PartType0/" + name]
    xa = da[()][np.argsort(a["PartType0/ParticleIDs"][()])] * da.attrs[key][0]
    xc = dc[()][np.argsort(c["PartType0/ParticleIDs"][()])] * dc.attrs[key][0]
    scale = np.max(np.abs(xc))
    err = np.max(np.abs(xa - xc)) / scale
    print("%-15s astro vs code units in cgs: max |difference| / max |value| = %.2e" % (name, err))
    worst = max(worst, err)
want = {"Unit length in cgs (U_L)": 3.0856775814913673e21, "Unit mass in cgs (U_M)": 1.98841e43,
        "Unit time in cgs (U_t)": 3.15576e16}
ok = worst <= 1e-10 and a["Header"].attrs["Time"] > 0
for k, v in want.items():
    got = a["Units"].attrs[k][0]
    ok = ok and abs(got - v) <= 1e-15 * v
    print("Units/%s = %.10g (the IC's %.10g)" % (k, got, v))
o = h5py.File(w + "/ro/snapshot_0001.h5", "r")
ol = o["Units"].attrs["Unit length in cgs (U_L)"][0]
oc = o["PartType0/Coordinates"].attrs[key][0]
print("-units_length_cgs 2: Units/U_L = %g, Coordinates' factor %g" % (ol, oc))
ok = ok and ol == 2 and oc == 2
sys.exit(0 if ok else 1)
PY
