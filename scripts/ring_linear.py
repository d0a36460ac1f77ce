#!/usr/bin/python3
"""Linear stability of the ring scene's initial state (METHODS §6.10), independent of SPH.

The 2-D isothermal ring about GM = 1 with surface density Sigma0(r) (the scene's Gaussian of width w,
truncated where Sigma0 = 0.01, or the annulus with Gaussian edge tapers) in the pressure-corrected
rotation Omega^2 = 1/r^3 + (c^2/r) dlnSigma0/dr. Perturbations ~ exp(i(m phi - omega t)) obey

    omega s = m Omega s - (i/r) d(r Sigma0 u)/dr + m Sigma0 v / r
    omega u = m Omega u + 2 i Omega v - i c^2 d(s / Sigma0)/dr
    omega v = m Omega v - i kappa^2 / (2 Omega) u + m c^2 s / (Sigma0 r)

(s surface density, u radial and v azimuthal velocity), discretised on a staggered grid (u on the
cell faces, u = 0 at the two ends) and solved as a dense eigenproblem. Im(omega) > 0 is growth; the
growth rate is printed in units of Omega(r = 1) = 1 and as e-foldings per orbit (2 pi Im omega).
A physical mode must be the same at two grid sizes: the table gives both. Measured: the scene's
default ring (w = 0.1, c = 0.05, w = 2H) has no converged unstable mode (<= 0.02 at m <= 12, changing
with the grid); narrower rings are Rossby-wave unstable: w = 0.07 grows at 0.05, w = 0.05 at 0.27 (m = 4).
The annulus's inner taper reaches small radii where H = c/Omega is tiny: its modes with pattern speed
near Omega(inner edge) change with the grid until the cells resolve that H (they are not physical).

Usage: ring_linear.py [--c 0.05] [--width 0.1] [--variant gaussian|annulus] [--m 1 2 ... 12]
                      [--cells 300]
"""
import argparse
import sys

import numpy as np

TRUNCATE = 3.03  # as the scene: Sigma0 = 0.01 at the truncation


def profile(variant, w):
    """Sigma0, dlnSigma0/dr and d2lnSigma0/dr2 of the scene, and its radial extent."""
    if variant == "gaussian":
        lo, hi = 1 - TRUNCATE * w, 1 + TRUNCATE * w
        sig = lambda r: np.exp(-(r - 1) ** 2 / (2 * w * w))
        dl = lambda r: -(r - 1) / (w * w)
        return lo, hi, sig, dl
    ri, ro = 0.5, 1.5
    lo, hi = ri - TRUNCATE * w, ro + TRUNCATE * w

    def dist(r):
        return np.where(r < ri, ri - r, np.where(r > ro, r - ro, 0.0))

    sig = lambda r: np.exp(-dist(r) ** 2 / (2 * w * w)) if w > 0 else np.ones_like(r)
    dl = lambda r: (np.where(r < ri, ri - r, 0.0) - np.where(r > ro, r - ro, 0.0)) / (w * w) if w > 0 else 0 * r
    return lo, hi, sig, dl


def growth(m, c, variant, w, cells):
    lo, hi, sig, dl = profile(variant, w)
    n = cells
    dr = (hi - lo) / n
    rc = lo + (np.arange(n) + 0.5) * dr  # cell centres: s, v
    rf = lo + np.arange(1, n) * dr  # interior faces: u
    om2 = lambda r: 1 / r**3 + c * c / r * dl(r)
    if np.any(om2(rc) <= 0) or np.any(om2(rf) <= 0):
        raise SystemExit("ring_linear.py: the pressure gradient exceeds gravity somewhere (Omega^2 <= 0)")
    # kappa^2 = r^-3 d(r^4 Omega^2)/dr, numerically (analytic profiles, tiny step)
    eps = 1e-6
    kap2 = lambda r: ((r + eps) ** 4 * om2(r + eps) - (r - eps) ** 4 * om2(r - eps)) / (2 * eps) / r**3
    Oc, Of = np.sqrt(om2(rc)), np.sqrt(om2(rf))
    Sc, Sf = sig(rc), sig(rf)
    Sfull = sig(lo + np.arange(n + 1) * dr)  # all faces
    ns, nv, nu = n, n, n - 1
    N = ns + nv + nu
    S0, V0, U0 = 0, ns, ns + nv
    A = np.zeros((N, N), dtype=complex)
    for i in range(n):
        A[S0 + i, S0 + i] += m * Oc[i]
        A[S0 + i, V0 + i] += m * Sc[i] / rc[i]
        # -(i/r) d(r Sigma0 u)/dr with u on faces i-1/2 (index i-1) and i+1/2 (index i)
        for f, sgn in ((i, 1.0), (i - 1, -1.0)):
            if 0 <= f < nu:
                rface = rf[f]
                A[S0 + i, U0 + f] += -1j * sgn * rface * Sfull[f + 1] / (dr * rc[i])
        A[V0 + i, V0 + i] += m * Oc[i]
        A[V0 + i, S0 + i] += m * c * c / (Sc[i] * rc[i])
        # -i kappa^2/(2 Omega) u at the centre: mean of the two faces
        k = -1j * kap2(rc[i]) / (2 * Oc[i])
        for f in (i - 1, i):
            if 0 <= f < nu:
                A[V0 + i, U0 + f] += 0.5 * k
    for f in range(nu):
        A[U0 + f, U0 + f] += m * Of[f]
        for i in (f, f + 1):  # v at the face: mean of the two centres
            A[U0 + f, V0 + i] += 0.5 * 2j * Of[f]
        # -i c^2 d(s/Sigma0)/dr between centres f and f+1
        A[U0 + f, S0 + f + 1] += -1j * c * c / (Sc[f + 1] * dr)
        A[U0 + f, S0 + f] += 1j * c * c / (Sc[f] * dr)
    ev = np.linalg.eigvals(A)
    return ev


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--c", type=float, default=0.05)
    ap.add_argument("--width", type=float, default=0.1)
    ap.add_argument("--variant", choices=["gaussian", "annulus"], default="gaussian")
    ap.add_argument("--m", type=int, nargs="+", default=list(range(1, 13)))
    ap.add_argument("--cells", type=int, default=300)
    a = ap.parse_args()
    if not (a.c > 0 and a.width >= 0 and a.cells >= 20):
        sys.exit("ring_linear.py: need --c > 0, --width >= 0, --cells >= 20")
    print("ring %s, w = %g, c = %g: fastest growth per m (Im omega, Omega(1) = 1)" % (a.variant, a.width, a.c))
    print("| m | growth rate (%d cells) | (%d cells) | e-foldings per orbit | pattern speed Re(omega)/m |" %
          (a.cells, 2 * a.cells))
    print("|---|---|---|---|---|")
    for m in a.m:
        g = []
        for cells in (a.cells, 2 * a.cells):
            ev = growth(m, a.c, a.variant, a.width, cells)
            g.append(ev[np.argmax(ev.imag)])
        speed = "%.4f" % (g[1].real / m) if m else "-"
        print("| %d | %.4f | %.4f | %.2f | %s |" % (m, g[0].imag, g[1].imag, 2 * np.pi * g[1].imag, speed))


if __name__ == "__main__":
    main()
