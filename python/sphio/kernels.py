"""SPH kernels as the code defines them (support-radius convention W = C_d / H^d w(r/H), docs/methods.md)
and a kernel-interpolated map of a snapshot's field."""
import numpy as np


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
