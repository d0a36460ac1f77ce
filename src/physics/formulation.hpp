#pragma once
// The two formulations' equations, in one place (METHODS §3). Both are the generalised form of
// Hopkins (2013, MNRAS 428, 2840): particle i carries a weight X_i, the pair sums use X_j, and its
// volume is V_i = X_i / Y_i with Y_i = sum_j X_j W(r_ij, H_i).
//   SSPH, standard SPH with grad-h terms (Springel & Hernquist 2002; METHODS §3a):
//     X = m, Y = rho, P = (gamma - 1) rho u.
//   DISPH, density-independent SPH (Saitoh & Makino 2013; Hopkins 2013's pressure-energy form;
//   METHODS §3b): X = U = m u, Y = q (the energy density), P = (gamma - 1) q, so that P is smooth
//   across a contact discontinuity where rho is not.
// The momentum equation is a_i = -sum_j X_i X_j [f_ij A_i grad W(H_i) + f_ji A_j grad W(H_j)] / m_i
// with the grad-h factors f_ij = 1 - ftilde_i / X_j (hydro_impl.hpp's force pairs); the per-particle
// parts of it are here. The hydro passes take the formulation as a compile-time flag (DI) in the
// pair loops and choose per evaluation elsewhere; both call these functions.
namespace sph {

template <bool DI> struct FormulationEq;

/// SSPH.
template <> struct FormulationEq<false> {
  /// The weight X_j of the pair sums.
  static double weight(double m, double /*u*/) { return m; }
  /// ftilde_i of the grad-h factor, from the H derivative of Y (Sdrho: of sum m W; SdU: of sum U W)
  /// over the number density's (denom = d S - Sdn).
  static double gradh(double Sdrho, double /*SdU*/, double denom) { return -Sdrho / denom; }
  static double pressure(double g, double rho, double /*q*/, double u) { return (g - 1.0) * rho * u; }
  /// A_i of the momentum equation: P / rho^2.
  static double force_factor(double /*gm1*/, double P, double rho, double /*u*/) { return P / (rho * rho); }
  /// The ambient pressure's part of A_i (the force feels P - P_b): P_b / rho^2.
  static double ambient_factor(double Pb, double /*A*/, double /*P*/, double rho) { return Pb / (rho * rho); }
  /// The volume V = X / Y for the corrected gradients: m / rho.
  static double volume(double /*g*/, double m, double /*u*/, double rho, double /*P*/) { return m / rho; }
};

/// DISPH.
template <> struct FormulationEq<true> {
  static double weight(double m, double u) { return m * u; }
  static double gradh(double /*Sdrho*/, double SdU, double denom) { return -SdU / denom; }
  static double pressure(double g, double /*rho*/, double q, double /*u*/) { return (g - 1.0) * q; }
  /// A_i = (gamma - 1) u / q = (gamma - 1)^2 u / P (0 where P is not positive).
  static double force_factor(double gm1, double P, double /*rho*/, double u) {
    return P > 0 ? gm1 * gm1 * u / P : 0.0;
  }
  /// A_i P_b / P = (gamma - 1)^2 u P_b / P^2.
  static double ambient_factor(double Pb, double A, double P, double /*rho*/) { return P > 0 ? A * Pb / P : 0.0; }
  /// V = U / q = (gamma - 1) m u / P (m / rho where P is not positive).
  static double volume(double g, double m, double u, double rho, double P) {
    return P > 0 ? (g - 1.0) * m * u / P : m / rho;
  }
};

} // namespace sph
