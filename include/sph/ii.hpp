#pragma once
// The Imaeda-Inutsuka velocity-separation solve (METHODS §5.4, level 0): given the fluid velocity
// u at frozen positions, the particle velocities V minimise
//   Phi(V) = 1/2 |S V - u|_W^2 + lambda/2 |V - u|_W^2,   W = diag(m_i / rho~_i),
// i.e. (S^T W S + lambda W) V = (S^T W + lambda W) u, one SPD system per velocity component with the
// same scalar operator, solved by a KSP with options prefix ii_ (CG and Jacobi unless -ii_ksp_type /
// -ii_pc_type say otherwise). The operator is a shell (two neighbour gathers through the halo per
// product) or the assembled MPIAIJ product S^T W S + lambda W (-ii_operator assembled, for PETSc's
// own preconditioners). Our own preconditioners: Jacobi-scaled Neumann series and Chebyshev
// polynomials of the operator (-ii_preconditioner neumann|chebyshev, degree -ii_poly_degree).
#include <petscsnes.h>

#include <vector>

#include "sph/config.hpp"
#include "sph/hydro.hpp"

namespace sph {

/// Per-solve and accumulated solver record.
struct IIStats {
  long long solves = 0;     // one per velocity solve (all components)
  long long krylov = 0;     // Krylov iterations, summed over components
  long long failures = 0;   // solves whose KSP (SNES) did not converge
  long long newton = 0;     // Newton iterations (level 1)
  int last_newton = 0, newton_max = 0;
  double seconds = 0;
  // last solve
  int last_krylov = 0;
  double last_r0 = 0, last_r = 0; // initial and final residual 2-norms (summed in quadrature over components)
  double last_rel = 0;            // last_r / |b|
  double last_sigma = 0;          // rms(V - u) / mean c over the owned particles (global)
  double last_seconds = 0;
  int last_reason = 0;    // KSPConvergedReason (level 0, mass matrix) or SNESConvergedReason (level 1)
  bool last_snes = false; // the last solve was level 1's Newton-Krylov solve
  double max_rel = 0;             // worst final relative residual over the run
  double sigma_max = 0;
  double lambda_max = 0, lambda_mean_sum = 0; // -ii_lambda_mode compression: over the set_local_lambda calls
  long long lambda_sets = 0;
};

template <int D> class IISolver {
public:
  IISolver(MPI_Comm comm, const Config &cfg, Hydro<D> &hydro) : comm_(comm), cfg_(cfg), hydro_(hydro) {}
  ~IISolver();
  IISolver(const IISolver &) = delete;
  IISolver &operator=(const IISolver &) = delete;
  /// Creates the KSP (reads -ii_ksp_*/-ii_pc_* now, so they count as used options).
  PetscErrorCode create();
  /// Sets up S at the state of `in` (positions and support radii).
  PetscErrorCode setup(const HydroState &in);
  /// Sets up S alone (for smooth()): no normal operator, preconditioner or spectrum estimate.
  PetscErrorCode setup_smoothing(const HydroState &in);
  /// V (dim * n interleaved) with smoothing closest to rhs (dim * n) in the sense above; V holds
  /// the previous solution on input (used by -ii_initial_guess previous). c: sound speeds (for
  /// the noise level sigma), ids: deterministic perturbation of the "perturbed" guess.
  PetscErrorCode solve(const double *rhs, double *V, const double *c, const std::int64_t *ids);
  /// Level 1: V with S(x0 + dt V) V + lambda (V - u) = u, x0 and the support radii from `in`
  /// (Jacobian-free Newton-Krylov, SNES prefix ii_, preconditioned by the assembled S(x0) + lambda I;
  /// V holds the initial guess (u unless -ii_initial_guess previous)).
  PetscErrorCode solve_implicit(const HydroState &in, double dt, const double *u, double *V, const double *c);
  PetscErrorCode residual(Vec V, Vec F);
  /// y = S v for each component (the fluid velocity of particle velocities v).
  PetscErrorCode smooth(const double *v, double *y);
  const IIStats &stats() const { return stats_; }
  /// -ii_lambda_mode compression: lambda_i = lambda + (lambda_c - lambda) xi_i from the fluid velocity's
  /// divergence and curl magnitude of the last evaluation, xi_i = |div| / (|div| + |curl| + 1e-8 c/H);
  /// call before setup() / solve_implicit(). A no-op in the constant mode.
  PetscErrorCode set_local_lambda(int n, const double *div, const double *curl, const double *c, const double *H);

  /// Applies the operator (shell MATOP_MULT) or the polynomial preconditioner.
  PetscErrorCode apply_normal(Vec x, Vec y);
  /// y = A x with the operator of the last setup (shell or assembled), on arrays of the owned particles.
  PetscErrorCode apply_normal_array(const double *x, double *y);
  PetscErrorCode apply_poly(Vec x, Vec y);
  PetscErrorCode diagonal(Vec d);

private:
  PetscErrorCode ensure_size(int n);
  PetscErrorCode estimate_lmax();
  MPI_Comm comm_;
  const Config &cfg_;
  Hydro<D> &hydro_;
  KSP ksp_ = nullptr;
  SNES snes_ = nullptr; // level 1
  Mat J_ = nullptr, P_ = nullptr;
  Vec X_ = nullptr, R_ = nullptr;
  HydroState base_;
  std::vector<double> xt_, u1_, comp_, out_, y_;
  double dt1_ = 0;
  Mat A_ = nullptr;      // shell or assembled normal operator
  Vec b_ = nullptr, x_ = nullptr, r_ = nullptr, t1_ = nullptr, t2_ = nullptr, t3_ = nullptr;
  int n_ = -1;
  const double *lam() const { return cfg_.ii_lambda_local ? lam_.data() : nullptr; }
  double lambda_at(int i) const { return cfg_.ii_lambda_local ? lam_[i] : cfg_.ii_lambda; }
  std::vector<double> lam_;  // lambda_i per owned particle (-ii_lambda_mode compression)
  std::vector<double> dinv_; // inverse diagonal of the operator (polynomial preconditioners)
  double lmax_ = 1.0;        // largest eigenvalue estimate of D^-1 A
  PetscReal rtol_ = 1e-8, atol_ = 1e-50; // the user's tolerances (-ii_ksp_rtol, -ii_ksp_atol)
  PetscInt maxit_ = 1000;
  IIStats stats_;
};

} // namespace sph
