#pragma once
// Artificial-viscosity switches as pure per-particle functions (METHODS §4.4-4.6, §4.9): the
// gradient pass of the hydro supplies the matrix-corrected velocity gradient, these functions turn it
// into switch indicators, and the post-step update advances alpha (and the SPHENIX conduction
// alpha_D) by one step. Kept free of particle containers so they can be tested on synthetic fields.
#include <cmath>

#include "sph/config.hpp"

namespace sph {

/// Eigenvalues (ascending) and the eigenvector of the smallest one of a symmetric d x d matrix
/// (row-major, d <= 3), by cyclic Jacobi rotations.
void symmetric_eigen(int d, const double *A, double *lambda, double *n1);

/// Inverse of a d x d matrix (row-major); returns false when it is (numerically) singular.
bool invert_matrix(int d, const double *A, double *Ainv);

/// Compression-switch indicator of a velocity gradient G (row a = d v_a / d x_b), METHODS §4.9(i):
/// I = -lambda_1 / (|lambda_2| + |lambda_3| + omega/2 + eps c/H), M = -lambda_1 H / c, with lambda the
/// eigenvalues of the strain rate (G + G^T)/2 and omega = |curl v|. n1 is the compression direction.
struct CompressionIndicator {
  double indicator = 0, mach = 0;
  double n1[3] = {0, 0, 0};
};
CompressionIndicator compression_indicator(int d, const double *G, double c, double H, double eps);

/// One step of the compression switch's hysteresis (state s in {0, 1} and the time the off
/// condition has lasted): on when I > theta_on and M > M_on; off once I < theta_off or M < M_off
/// has held for tau_off = H / (l c). Returns the new alpha = alpha_max s.
struct CompressionState {
  double on = 0, off_time = 0;
};
double compression_update(const Config &cfg, CompressionState &s, double indicator, double mach, double dt, double c,
                          double H);

/// Cullen & Dehnen (2010) local alpha from the gradient of v and of the acceleration, the limiter R
/// and the signal velocity (METHODS §4.5, H the support radius).
double cullen_dehnen_alpha_loc(int d, const double *G, const double *Ga, double R, double vsig, double H,
                               double alpha_max);

/// Cullen-Dehnen update: instant rise to alpha_loc, else exponential decay with tau = H / (2 l v_sig).
inline double cullen_dehnen_update(double alpha, double alpha_loc, double dt, double H, double vsig, double l) {
  if (alpha < alpha_loc) return alpha_loc;
  const double tau = vsig > 0 ? H / (2.0 * l * vsig) : 1e300;
  return alpha_loc + (alpha - alpha_loc) * std::exp(-dt / tau);
}

/// SPHENIX update (Borrow et al. 2022; METHODS §4.6) from div v now and one step ago.
inline double sphenix_update(double alpha, double div, double div_prev, double dt, double c, double H,
                             double alpha_min, double alpha_max, double l) {
  const double ddiv = dt > 0 ? (div - div_prev) / dt : 0.0;
  const double S = div < 0 ? H * H * std::fmax(0.0, -ddiv) : 0.0;
  const double alpha_loc = alpha_max * S / (c * c + S);
  if (alpha_loc > alpha) alpha = alpha_loc;
  else {
    const double r = dt * c * l / H; // implicit decay, stable for any dt
    alpha = (alpha + alpha_loc * r) / (1.0 + r);
  }
  return std::fmax(alpha, alpha_min);
}

/// Morris & Monaghan (1997) rate with Rosswog's bounded source: dalpha/dt = -(alpha - alpha_min)/tau
/// + max(-div v, 0)(alpha_max - alpha), tau = h/(sigma c), h = H/2 (Monaghan convention).
inline double morris_monaghan_rate(double alpha, double div, double c, double H, double alpha_min, double alpha_max,
                                   double sigma) {
  const double tau = 0.5 * H / (sigma * c);
  return -(alpha - alpha_min) / tau + std::fmax(-div, 0.0) * (alpha_max - alpha);
}

/// SPHENIX conduction coefficient (METHODS §4.7): explicit step of dalpha_D/dt = beta_D H lap(u)/sqrt(u)
/// - alpha_D v_sig / H, bounded below by 0 and above by alpha_D,max (1 - max_ngb alpha / alpha_max).
inline double sphenix_conduction_update(double aD, double lap_u, double u, double vsig, double H, double dt,
                                        double alpha_ngb_max, const Config &cfg) {
  const double rate = cfg.ac_beta * H * lap_u / std::sqrt(std::fmax(u, 1e-300)) - aD * vsig / H;
  aD = std::fmax(aD + rate * dt, 0.0);
  const double limit = cfg.ac_alpha_max * (1.0 - alpha_ngb_max / cfg.av_alpha_max);
  return std::fmin(aD, std::fmax(limit, 0.0));
}

} // namespace sph
