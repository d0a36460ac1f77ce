"""Read sph snapshots (GADGET/SWIFT HDF5 layout) into numpy.

    import sys; sys.path.insert(0, "scripts")
    import sphio
    s = sphio.load("output/sod_3d/snapshot_0001.h5")
    s.x, s.rho, s.time          # positions [N, dim], density [N], header time

Every dataset of /PartType0 is available by its file name (s["Density"]) and by a short alias
(x, v, m, u, rho, P, h, H, ids, c, a). Vectors are trimmed to the run's dimension.
"""
import json
import os

import h5py
import numpy as np

ALIASES = {
    "x": "Coordinates", "v": "Velocities", "m": "Masses", "u": "InternalEnergy", "rho": "Density",
    "P": "Pressure", "h": "SmoothingLength", "H": "KernelSupportRadius", "ids": "ParticleIDs",
    "c": "SoundSpeed", "a": "Accelerations",
}


class Snapshot:
    def __init__(self, path):
        self.path = path
        with h5py.File(path, "r") as f:
            hdr = f["Header"].attrs
            self.time = float(hdr["Time"])
            self.dim = int(hdr["Dimension"])
            self.box = np.array(hdr["BoxSize"], dtype=float)[: self.dim]
            self.scene = hdr["Scene"].decode() if isinstance(hdr["Scene"], bytes) else str(hdr["Scene"])
            self.n = int(hdr["NumPart_Total"][0]) + (int(hdr["NumPart_Total_HighWord"][0]) << 32)
            self.parameters = {k: (v.decode() if isinstance(v, bytes) else str(v))
                               for k, v in f["Parameters"].attrs.items()} if "Parameters" in f else {}
            self.fields = {}
            for name, ds in f["PartType0"].items():
                data = ds[...]
                if data.ndim == 2 and data.shape[1] == 3:
                    data = data[:, : self.dim]
                self.fields[name] = data

    def __getitem__(self, name):
        return self.fields[ALIASES.get(name, name)]

    def __getattr__(self, name):
        if name in ALIASES and ALIASES[name] in self.__dict__.get("fields", {}):
            return self.fields[ALIASES[name]]
        raise AttributeError(name)


def load(path):
    """The snapshot at path."""
    return Snapshot(path)


def snapshots(output_dir):
    """Sorted snapshot paths of a run directory."""
    return sorted(os.path.join(output_dir, f) for f in os.listdir(output_dir)
                  if f.startswith("snapshot_") and f.endswith(".h5"))


def summary(output_dir):
    """The run's summary.json as a dict."""
    with open(os.path.join(output_dir, "summary.json")) as f:
        return json.load(f)
