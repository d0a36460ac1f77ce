#pragma once
// Particle regularisation against the particle-noise ("Imaeda") problem (-sph_regularise, issue 32):
// the equations of each regulariser in one place.
//
// zero_mean, the seed talk's proposal: a pairwise central force that repels closer than the local
// mean spacing s_ij = (s_i + s_j) / 2, s = (m / rho)^(1/d), and attracts beyond it, with a profile
// whose moment int_0^Q f(q) q^d dq vanishes. That moment is the pressure a pairwise central force
// adds to a smooth density field (its virial), so the force moves particles towards an even spacing
// without acting as an extra pressure on the flow: it converges to plain SPH as the neighbour number
// grows. Profile f(q) = (1 - q / q_c) (Q - q) / Q for q < Q, zero beyond, q = r / s_ij: repulsive
// inside q_c (-sph_regularise_range, 1: the mean spacing), with Q = q_c (d + 3) / (d + 1) from the
// zero moment (at q_c = 1: 2, 5/3 and 3/2 in 1-, 2- and 3-D). Q must lie within the kernel's support.
// On particle i:
//   a_i = kappa sum_j m_j (P_i / rho_i^2 + P_j / rho_j^2) f(q_ij) xhat_ij / s_ij,
// kappa = -sph_regularise_strength, a fraction of the pressure force's own scale. Where the pressure
// is too weak to rearrange the particles (a cold disc), -sph_regularise_speed V > 0 replaces
// P_k / rho_k^2 by V^2 / rho_k: the scale of an isothermal gas of sound speed V, whatever the
// pressure. The pair term is
// symmetric and central, so momentum and angular momentum are conserved; its work goes into the
// internal energies, half to each particle of the pair,
//   du_i/dt = -1/2 kappa sum_j m_j (P_i / rho_i^2 + P_j / rho_j^2) f(q_ij) (v_ij . xhat_ij) / s_ij,
// so that the total energy is conserved as well.
//
// shift, the seed's "move only" in the form of Lind, Xu, Stansby & Rogers (2012): after each step every
// fluid particle moves down the gradient of the particle concentration,
//   dx_i = -beta H_i^2 g_i,  g_i = sum_j V_j grad_i W(r_ij, H_i)  (the E0 vector; C = sum_j V_j W_ij),
// beta = -sph_regularise_strength, capped at a quarter of the local mean spacing, and its fields follow
// to first order, phi_i += dx_i . grad phi_i with the kernel gradient sum_j V_j (phi_j - phi_i) grad W,
// for u and each velocity component. Nothing is conserved exactly: the shift moves mass, momentum and
// energy by O(dx^2) (summary.json's conservation block says by how much). With kdk only; the step's first
// kick uses the accelerations at the positions before the shift.
namespace sph {

enum class Regularise { None, ZeroMean, Shift };

/// The zero-mean profile's range Q in units of the mean spacing, for the crossing q_c, in dim dimensions.
inline double zero_mean_range(int dim, double qc) { return qc * (dim + 3.0) / (dim + 1.0); }

/// f(q) = (1 - q/q_c)(Q - q)/Q on [0, Q), 0 beyond: +1 at contact, 0 at q_c, negative out to Q.
inline double zero_mean_profile(double q, double qc, double Q) { return q < Q ? (1.0 - q / qc) * (Q - q) / Q : 0.0; }

} // namespace sph
