#pragma once
// The pair terms of the artificial viscosity and conduction, one function each (METHODS §4), as the
// force loop of hydro_impl.hpp uses them for a pair i, j. Branch-free (sph/branchless.hpp): the
// loop is vectorised over the partners j.
#include <cmath>

#include "sph/branchless.hpp"

namespace sph {

/// Monaghan (1997) signal-velocity viscosity, Pi_ij = -alpha_ij (c_i + c_j - beta w) w / (rho_i + rho_j),
/// w = min(v_ij . xhat_ij, 0) the approach speed (alpha_ij includes the switch factors).
inline double pi_monaghan97(double alpha_ij, double ci, double cj, double beta, double w, double rho_sum) {
  return -alpha_ij * (ci + cj - beta * w) * w / rho_sum;
}

/// Monaghan & Gingold (1983): Pi_ij = (-alpha_ij cbar mu + beta sw mu^2) / rhobar with
/// mu = hbar w r / (r^2 + 0.01 hbar^2), hbar = (H_i + H_j) / 4 (h = H / 2), sw the switches' factor.
inline double pi_monaghan_gingold(double alpha_ij, double sw, double ci, double cj, double beta, double Hi,
                                  double Hj, double w, double r, double r2, double rho_sum) {
  const double hbar = 0.25 * (Hi + Hj);
  const double mu = hbar * w * r / (r2 + 0.01 * hbar * hbar);
  return 2.0 * (-alpha_ij * 0.5 * (ci + cj) * mu + beta * sw * mu * mu) / rho_sum;
}

/// Price (2008) conduction: du_i/dt gets m_j k_ij (and du_j/dt -m_i k_ij), with the signal velocity
/// v_sig^u = sqrt(|P_i - P_j| / rhobar) and k_ij = alpha_u v_sig^u (u_i - u_j) Wbar' / rhobar.
inline double k_price08(double alpha_u, double Pi, double Pj, double rho_sum, double du, double wi, double wj) {
  const double rhobar = 0.5 * rho_sum;
  return alpha_u * std::sqrt(std::fabs(Pi - Pj) / rhobar) * du * 0.5 * (wi + wj) / rhobar;
}

/// SPHENIX conduction (Borrow et al. 2022): the pressure-weighted alpha_D, the signal velocity
/// v_D = abar (sqrt(2 |P_i - P_j| / (rho_i + rho_j)) + |v_r|) / 2, and the grad-h weighted kernel
/// gradients f_ij W'_i / rho_i + f_ji W'_j / rho_j.
inline double k_sphenix(double aDi, double aDj, double Pi, double Pj, double rhoi, double rhoj, double vr, double du,
                        double fwi, double fwj) {
  const double abar = pick(Pi + Pj > 0, (Pi * aDi + Pj * aDj) / (Pi + Pj), 0.0);
  const double vD = abar * 0.5 * (std::sqrt(2.0 * std::fabs(Pi - Pj) / (rhoi + rhoj)) + std::fabs(vr));
  return vD * du * (fwi / rhoi + fwj / rhoj);
}

} // namespace sph
