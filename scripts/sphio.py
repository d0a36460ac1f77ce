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
            self.origin = (np.array(hdr["BoxOrigin"], dtype=float)[: self.dim] if "BoxOrigin" in hdr
                           else np.zeros(self.dim))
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


def entropy_change(output_dir):
    """Max over particles of |A/A0 - 1| between a run's first and last snapshot, with the entropic
    function A = u / rho^(gamma - 1) (gamma from summary.json)."""
    gamma = summary(output_dir)["method"]["gamma"]

    def entropic(path):
        s = load(path)
        o = np.argsort(s.ids)
        return s.u[o] / s.rho[o] ** (gamma - 1.0)

    paths = snapshots(output_dir)
    return float(np.max(np.abs(entropic(paths[-1]) / entropic(paths[0]) - 1)))


# --- SPH kernels (METHODS §1.2, support-radius convention W = C_d / H^d w(r/H)) -------------------
def _pos(x):
    return np.maximum(x, 0.0)


KERNELS = {
    "m4": (lambda q: _pos(1 - q) ** 3 - 4 * _pos(0.5 - q) ** 3, (8 / 3, 80 / (7 * np.pi), 16 / np.pi)),
    "m6": (lambda q: _pos(1 - q) ** 5 - 6 * _pos(2 / 3 - q) ** 5 + 15 * _pos(1 / 3 - q) ** 5,
           (243 / 40, 15309 / (478 * np.pi), 2187 / (40 * np.pi))),
    "wendland_c2": (None, (5 / 4, 7 / np.pi, 21 / (2 * np.pi))),
    "wendland_c4": (None, (3 / 2, 9 / np.pi, 495 / (32 * np.pi))),
    "wendland_c6": (None, (55 / 32, 78 / (7 * np.pi), 1365 / (64 * np.pi))),
}


def kernel(name, dim):
    """w(q) and C_d of a kernel for dimension dim (the 1-D Wendland forms differ)."""
    a = lambda q: _pos(1 - q)  # noqa: E731
    wend = {
        ("wendland_c2", 1): lambda q: a(q) ** 3 * (1 + 3 * q),
        ("wendland_c2", 2): lambda q: a(q) ** 4 * (1 + 4 * q),
        ("wendland_c4", 1): lambda q: a(q) ** 5 * (1 + 5 * q + 8 * q * q),
        ("wendland_c4", 2): lambda q: a(q) ** 6 * (1 + 6 * q + 35 / 3 * q * q),
        ("wendland_c6", 1): lambda q: a(q) ** 7 * (1 + 7 * q + 19 * q * q + 21 * q ** 3),
        ("wendland_c6", 2): lambda q: a(q) ** 8 * (1 + 8 * q + 25 * q * q + 32 * q ** 3),
    }
    w, C = KERNELS[name]
    if w is None:
        w = wend[(name, 1 if dim == 1 else 2)]
    return w, C[dim - 1]


def interpolate_map(snap, field="Density", npix=256, axis=2, level=None, extent=None):
    """Kernel-interpolated map of a field on a regular grid: sum_j (m_j / rho_j) f_j W(|x - x_j|, H_j)
    (for Density: sum_j m_j W). 2-D runs: the plane; 3-D: the slice through `level` (default: box centre)
    normal to `axis`. Periodic images are included. Returns (image[ny, nx], extent)."""
    dim = snap.dim
    w, C = kernel(snap.parameters.get("sph_kernel", "m4"), dim)
    x = snap["Coordinates"]
    H = snap["KernelSupportRadius"]
    m = snap["Masses"]
    rho = snap["Density"]
    f = m if field == "Density" else m / rho * snap[field]
    box = snap.box
    if dim == 2:
        ax0, ax1 = 0, 1
    else:
        ax0, ax1 = [a for a in range(3) if a != axis]
    L0, L1 = box[ax0], box[ax1]
    nx = npix
    ny = max(1, int(round(npix * L1 / L0)))
    dx0, dx1 = L0 / nx, L1 / ny
    img = np.zeros((ny, nx))
    o0, o1 = snap.origin[ax0], snap.origin[ax1]
    px, py = x[:, ax0] - o0, x[:, ax1] - o1
    weight = f.copy()
    Hp = H.copy()
    if dim == 3:
        z0 = snap.origin[axis] + box[axis] / 2 if level is None else level
        dz = x[:, axis] - z0
        dz -= box[axis] * np.round(dz / box[axis])
        near = np.abs(dz) < H
        px, py, weight, Hp, dz = px[near], py[near], weight[near], H[near], dz[near]
    K = int(np.ceil(Hp.max() / min(dx0, dx1))) + 1
    i0 = np.floor(px / dx0).astype(int)
    j0 = np.floor(py / dx1).astype(int)
    for di in range(-K, K + 1):
        for dj in range(-K, K + 1):
            ii, jj = i0 + di, j0 + dj
            cx, cy = (ii + 0.5) * dx0, (jj + 0.5) * dx1
            r2 = (cx - px) ** 2 + (cy - py) ** 2
            if dim == 3:
                r2 = r2 + dz * dz
            q = np.sqrt(r2) / Hp
            ok = q < 1
            if not ok.any():
                continue
            val = weight[ok] * C / Hp[ok] ** dim * w(q[ok])
            np.add.at(img, (np.mod(jj[ok], ny), np.mod(ii[ok], nx)), val)
    return img, (o0, o0 + L0, o1, o1 + L1)
