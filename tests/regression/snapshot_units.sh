#!/usr/bin/env bash
# Issue 29, acceptance 2 (part): every particle dataset of a snapshot carries SWIFT's unit attributes,
# read as swiftsimio reads them -- one-element arrays (element 0 taken), exponents of U_I, U_L, U_M,
# U_T, U_t, the a- and h-scale exponents, the conversion factor to cgs and a description -- with
# exponents that are the field's dimension (Coordinates L, Velocities L/t, Density M/L^3,
# InternalEnergy L^2/t^2, Pressure M/(L t^2), Masses M, ...), a conversion factor equal to the product
# of the /Units group's factors to those powers, and /Units and /InternalCodeUnits as one-element
# arrays. Run on a 3-D Sod tube with the compression switch, on 2 ranks (its fields included), and on
# the 2-D shear with the velocity separation (ParticleVelocities) and DISPH (EnergyDensity).
# Spread: none (metadata; the same on every run and CPU).
source "$(dirname "$0")/common.sh"
quiet mpirun_n 2 "$SPH" -options_file "$ROOT/options/sod3d.opts" -scene_resolution 16 -ts_max_steps 2 \
  -av_switch compression -output_dir "$W/sod"
quiet "$SPH" -options_file "$ROOT/options/shear.opts" -scene_resolution 16 -ts_max_steps 2 \
  -velocity_separation ii -sph_formulation disph -output_dir "$W/shear"
/usr/bin/python3 - "$W/sod/snapshot_0001.h5" "$W/shear/snapshot_0001.h5" <<'PY'
import sys, h5py, numpy as np
dims = {"Coordinates": (1, 0, 0), "Velocities": (1, 0, -1), "ParticleVelocities": (1, 0, -1),
        "Masses": (0, 1, 0), "InternalEnergy": (2, 0, -2), "Density": (-3, 1, 0), "SmoothingLength": (1, 0, 0),
        "Pressure": (-1, 1, -2), "SoundSpeed": (1, 0, -1), "Accelerations": (1, 0, -2),
        "EnergyDensity": (-1, 1, -2), "ParticleIDs": (0, 0, 0)}
bad = []
for path in sys.argv[1:]:
    f = h5py.File(path, "r")
    units = {}
    for group in ("Units", "InternalCodeUnits"):
        for key, sym in (("Unit length in cgs (U_L)", "L"), ("Unit mass in cgs (U_M)", "M"),
                         ("Unit time in cgs (U_t)", "t"), ("Unit current in cgs (U_I)", "I"),
                         ("Unit temperature in cgs (U_T)", "T")):
            a = f[group].attrs[key]
            if np.shape(a) != (1,):
                bad.append("%s %s/%s has shape %s, not (1,)" % (path, group, key, np.shape(a)))
            elif group == "Units":
                units[sym] = float(a[0])
    seen = 0
    for name, d in f["PartType0"].items():
        at = d.attrs
        try:
            e = {s: at["U_%s exponent" % s][0] for s in "ILMTt"}
            a_exp, h_exp = at["a-scale exponent"][0], at["h-scale exponent"][0]
            cgs = at["Conversion factor to CGS (not including cosmological corrections)"][0]
            desc = at["Description"]
        except (KeyError, IndexError, TypeError) as err:
            bad.append("%s PartType0/%s: unit attribute missing or not an array (%s)" % (path, name, err))
            continue
        seen += 1
        want = np.prod([units[s] ** e[s] for s in "ILMTt"])
        if abs(cgs - want) > 1e-12 * abs(want) or a_exp != 0 or h_exp != 0 or not len(desc):
            bad.append("%s PartType0/%s: conversion %g (units give %g), a %g, h %g" % (path, name, cgs, want,
                                                                                    a_exp, h_exp))
        if name in dims and (e["L"], e["M"], e["t"]) != dims[name]:
            bad.append("%s PartType0/%s: exponents L %g M %g t %g, the field is %s" % (path, name, e["L"], e["M"],
                                                                                     e["t"], dims[name]))
    print("%s: %d datasets with unit attributes" % (path.split("/")[-2], seen))
need = {"ParticleVelocities", "EnergyDensity", "CompressionIndicator"}
have = set(h5py.File(sys.argv[1], "r")["PartType0"]) | set(h5py.File(sys.argv[2], "r")["PartType0"])
if need - have:
    bad.append("expected module datasets missing: %s" % sorted(need - have))
for b in bad:
    print("FAIL:", b)
sys.exit(1 if bad else 0)
PY
