#include "sph/ii.hpp"
#include "sph/options_check.hpp"

#include <petsc/private/petscimpl.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "sph/scene.hpp"

namespace sph {

namespace {

template <int D> PetscErrorCode shell_mult(Mat A, Vec x, Vec y) {
  PetscFunctionBeginUser;
  IISolver<D> *s;
  PetscCall(MatShellGetContext(A, &s));
  PetscCall(s->apply_normal(x, y));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode shell_diagonal(Mat A, Vec d) {
  PetscFunctionBeginUser;
  IISolver<D> *s;
  PetscCall(MatShellGetContext(A, &s));
  PetscCall(s->diagonal(d));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode pc_apply(PC pc, Vec x, Vec y) {
  PetscFunctionBeginUser;
  IISolver<D> *s;
  PetscCall(PCShellGetContext(pc, &s));
  PetscCall(s->apply_poly(x, y));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace

template <int D> PetscErrorCode snes_residual(SNES, Vec V, Vec F, void *ctx) {
  return static_cast<IISolver<D> *>(ctx)->residual(V, F);
}

template <int D> IISolver<D>::~IISolver() {
  if (ksp_) KSPDestroy(&ksp_);
  if (snes_) SNESDestroy(&snes_);
  if (J_) MatDestroy(&J_);
  if (P_) MatDestroy(&P_);
  if (X_) VecDestroy(&X_);
  if (R_) VecDestroy(&R_);
  if (A_) MatDestroy(&A_);
  for (Vec *v : {&b_, &x_, &r_, &t1_, &t2_, &t3_})
    if (*v) VecDestroy(v);
}

template <int D> PetscErrorCode IISolver<D>::create() {
  PetscFunctionBeginUser;
  if (cfg_.ii_level == 1) { // Newton-Krylov on F(V) = S(x0 + dt V) V + lambda (V - u) - u
    PetscCall(SNESCreate(comm_, &snes_));
    PetscCall(SNESSetOptionsPrefix(snes_, "ii_"));
    PetscCall(SNESSetType(snes_, SNESNEWTONLS));
    SNESLineSearch ls;
    PetscCall(SNESGetLineSearch(snes_, &ls));
    PetscCall(SNESLineSearchSetType(ls, SNESLINESEARCHBT));
    PetscCall(SNESSetTolerances(snes_, 1e-50, 1e-8, 0.0, 20, 10000));
    KSP ksp;
    PetscCall(SNESGetKSP(snes_, &ksp));
    PetscCall(KSPSetType(ksp, KSPGMRES));
    PetscCall(KSPSetTolerances(ksp, 1e-6, 1e-50, PETSC_DEFAULT, 500));
    PetscCall(SNESSetFromOptions(snes_));
    note_options_read("ii_", {"snes_", "ksp_", "pc_"});
  } // level 0's KSP as well: the set-up solve and the first drift velocity
  PetscCall(KSPCreate(comm_, &ksp_));
  PetscCall(KSPSetOptionsPrefix(ksp_, "ii_"));
  PetscCall(KSPSetType(ksp_, KSPCG));
  PetscCall(KSPSetTolerances(ksp_, 1e-8, 1e-50, 1e30, 1000));
  // Convergence on the true residual, relative to the largest right-hand side of the components
  // (set per solve through atol: a component can be zero, e.g. v_y of a plane shear).
  PetscCall(KSPSetNormType(ksp_, KSP_NORM_UNPRECONDITIONED));
  PC pc;
  PetscCall(KSPGetPC(ksp_, &pc));
  if (cfg_.ii_preconditioner == "petsc") {
    PetscCall(PCSetType(pc, PCJACOBI));
  } else {
    PetscCall(PCSetType(pc, PCSHELL));
    PetscCall(PCShellSetContext(pc, this));
    PetscCall(PCShellSetApply(pc, pc_apply<D>));
    PetscCall(PCShellSetName(pc, cfg_.ii_preconditioner == "neumann" ? "Jacobi-scaled Neumann series"
                                                                      : "Jacobi-scaled Chebyshev polynomial"));
  }
  PetscCall(KSPSetFromOptions(ksp_));
  note_options_read("ii_", {"ksp_", "pc_"});
  PetscCall(KSPGetTolerances(ksp_, &rtol_, &atol_, nullptr, &maxit_));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode IISolver<D>::ensure_size(int n) {
  PetscFunctionBeginUser;
  // Collective: the vectors are recreated on every rank when any rank's particle count changed (a
  // local test let the ranks whose count stayed go on to the solve while the others waited in
  // VecCreateMPI: Sod 1-D on three ranks hung at the first migration).
  int changed = n != n_ ? 1 : 0, any = 0;
  PetscCallMPI(MPI_Allreduce(&changed, &any, 1, MPI_INT, MPI_MAX, comm_));
  if (!any) PetscFunctionReturn(PETSC_SUCCESS);
  if (n_ >= 0) PetscCall(KSPReset(ksp_)); // new local sizes after a migration
  for (Vec *v : {&b_, &x_, &r_, &t1_, &t2_, &t3_})
    if (*v) PetscCall(VecDestroy(v));
  if (A_) PetscCall(MatDestroy(&A_));
  PetscCall(VecCreateMPI(comm_, n, PETSC_DETERMINE, &b_));
  for (Vec *v : {&x_, &r_, &t1_, &t2_, &t3_}) PetscCall(VecDuplicate(b_, v));
  if (!cfg_.ii_assembled) {
    PetscCall(MatCreateShell(comm_, n, n, PETSC_DETERMINE, PETSC_DETERMINE, this, &A_));
    PetscCall(MatShellSetOperation(A_, MATOP_MULT, (void (*)(void))shell_mult<D>));
    PetscCall(MatShellSetOperation(A_, MATOP_MULT_TRANSPOSE, (void (*)(void))shell_mult<D>)); // symmetric
    PetscCall(MatShellSetOperation(A_, MATOP_GET_DIAGONAL, (void (*)(void))shell_diagonal<D>));
    PetscCall(MatSetOption(A_, MAT_SYMMETRIC, PETSC_TRUE));
    PetscCall(MatSetOption(A_, MAT_SPD, PETSC_TRUE));
  }
  n_ = n;
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode IISolver<D>::setup(const HydroState &in) {
  PetscFunctionBeginUser;
  PetscCall(setup_smoothing(in));
  const double lambda = cfg_.ii_lambda;
  std::vector<double> diag(in.n);
  PetscCheck(!cfg_.ii_lambda_local || static_cast<int>(lam_.size()) == in.n, comm_, PETSC_ERR_PLIB,
             "-ii_lambda_mode compression: lambda_i not set for this state");
  hydro_.ii_normal_diagonal(lambda, diag.data(), lam());
  dinv_.resize(in.n);
  for (int i = 0; i < in.n; ++i) dinv_[i] = 1.0 / diag[i];
  if (cfg_.ii_assembled) {
    Mat S, WS;
    PetscCall(hydro_.ii_assemble(comm_, &S));
    PetscCall(MatDuplicate(S, MAT_COPY_VALUES, &WS));
    double *w;
    PetscCall(VecGetArray(t1_, &w));
    std::copy(hydro_.ii_weights().begin(), hydro_.ii_weights().end(), w);
    PetscCall(VecRestoreArray(t1_, &w));
    PetscCall(MatDiagonalScale(WS, t1_, nullptr));
    if (A_) PetscCall(MatDestroy(&A_));
    PetscCall(MatTransposeMatMult(S, WS, MAT_INITIAL_MATRIX, PETSC_DEFAULT, &A_));
    if (lam()) {
      PetscCall(VecGetArray(t1_, &w));
      for (int i = 0; i < in.n; ++i) w[i] *= lam_[i];
      PetscCall(VecRestoreArray(t1_, &w));
    } else {
      PetscCall(VecScale(t1_, lambda));
    }
    PetscCall(MatDiagonalSet(A_, t1_, ADD_VALUES));
    PetscCall(MatSetOption(A_, MAT_SYMMETRIC, PETSC_TRUE));
    PetscCall(MatSetOption(A_, MAT_SPD, PETSC_TRUE));
    PetscCall(MatDestroy(&S));
    PetscCall(MatDestroy(&WS));
  } else {
    PetscCall(PetscObjectStateIncrease((PetscObject)A_)); // the operator changed with the positions
  }
  if (cfg_.ii_preconditioner != "petsc") PetscCall(estimate_lmax());
  PetscCall(KSPSetOperators(ksp_, A_, A_));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode IISolver<D>::setup_smoothing(const HydroState &in) {
  PetscFunctionBeginUser;
  PetscCall(hydro_.ii_setup(in));
  PetscCall(ensure_size(in.n));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode IISolver<D>::diagonal(Vec d) {
  PetscFunctionBeginUser;
  double *p;
  PetscCall(VecGetArray(d, &p));
  for (int i = 0; i < n_; ++i) p[i] = 1.0 / dinv_[i];
  PetscCall(VecRestoreArray(d, &p));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode IISolver<D>::apply_normal(Vec x, Vec y) {
  PetscFunctionBeginUser;
  const double *px;
  double *py;
  PetscCall(VecGetArrayRead(x, &px));
  PetscCall(VecGetArray(y, &py));
  PetscCall(hydro_.ii_normal(px, py, cfg_.ii_lambda, lam()));
  PetscCall(VecRestoreArray(y, &py));
  PetscCall(VecRestoreArrayRead(x, &px));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode IISolver<D>::apply_normal_array(const double *x, double *y) {
  PetscFunctionBeginUser;
  double *p;
  PetscCall(VecGetArray(x_, &p));
  std::copy(x, x + n_, p);
  PetscCall(VecRestoreArray(x_, &p));
  PetscCall(MatMult(A_, x_, r_));
  const double *q;
  PetscCall(VecGetArrayRead(r_, &q));
  std::copy(q, q + n_, y);
  PetscCall(VecRestoreArrayRead(r_, &q));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// Power iteration for the largest eigenvalue of D^-1 A (deterministic start), with a margin: the
// polynomials need an upper bound of the spectrum.
template <int D> PetscErrorCode IISolver<D>::estimate_lmax() {
  PetscFunctionBeginUser;
  double *p;
  PetscInt lo;
  PetscCall(VecGetOwnershipRange(t1_, &lo, nullptr));
  PetscCall(VecGetArray(t1_, &p));
  for (int i = 0; i < n_; ++i) p[i] = 0.5 + hash_uniform(static_cast<std::uint64_t>(lo + i), 77);
  PetscCall(VecRestoreArray(t1_, &p));
  double est = 1.0;
  for (int it = 0; it < 20; ++it) {
    PetscReal nrm;
    PetscCall(VecNormalize(t1_, &nrm));
    PetscCall(MatMult(A_, t1_, t2_));
    PetscCall(VecGetArray(t2_, &p));
    for (int i = 0; i < n_; ++i) p[i] *= dinv_[i];
    PetscCall(VecRestoreArray(t2_, &p));
    PetscCall(VecNorm(t2_, NORM_2, &nrm));
    est = nrm;
    PetscCall(VecCopy(t2_, t1_));
  }
  lmax_ = 1.2 * est;
  PetscFunctionReturn(PETSC_SUCCESS);
}

// z = p(B) D^-1 x with B = D^-1 A: Richardson (Neumann series, omega = 1 / lmax) or the Chebyshev
// iteration on [lmax / 50, lmax], both from z = 0 with a fixed number of products: a fixed
// symmetric positive-definite polynomial preconditioner, usable inside CG.
template <int D> PetscErrorCode IISolver<D>::apply_poly(Vec x, Vec z) {
  PetscFunctionBeginUser;
  const int K = cfg_.ii_poly_degree;
  double *pr, *pd;
  const double *px, *pq;
  PetscCall(VecSet(z, 0.0));
  // r = D^-1 (x - A z) = D^-1 x
  PetscCall(VecGetArrayRead(x, &px));
  PetscCall(VecGetArray(r_, &pr));
  for (int i = 0; i < n_; ++i) pr[i] = dinv_[i] * px[i];
  PetscCall(VecRestoreArray(r_, &pr));
  PetscCall(VecRestoreArrayRead(x, &px));
  if (cfg_.ii_preconditioner == "neumann") {
    const double omega = 1.0 / lmax_;
    for (int k = 0; k <= K; ++k) {
      PetscCall(VecAXPY(z, omega, r_));
      if (k == K) break;
      PetscCall(MatMult(A_, z, t3_));
      PetscCall(VecGetArrayRead(x, &px));
      PetscCall(VecGetArrayRead(t3_, &pq));
      PetscCall(VecGetArray(r_, &pr));
      for (int i = 0; i < n_; ++i) pr[i] = dinv_[i] * (px[i] - pq[i]);
      PetscCall(VecRestoreArray(r_, &pr));
      PetscCall(VecRestoreArrayRead(t3_, &pq));
      PetscCall(VecRestoreArrayRead(x, &px));
    }
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  const double b = lmax_, a = lmax_ / 50.0;
  const double theta = 0.5 * (b + a), delta = 0.5 * (b - a), sigma = theta / delta;
  double rho0 = 1.0 / sigma;
  PetscCall(VecCopy(r_, t2_)); // d = r / theta
  PetscCall(VecScale(t2_, 1.0 / theta));
  for (int k = 0; k < K; ++k) {
    PetscCall(VecAXPY(z, 1.0, t2_));
    if (k == K - 1) break;
    PetscCall(MatMult(A_, t2_, t3_));
    PetscCall(VecGetArrayRead(t3_, &pq));
    PetscCall(VecGetArray(r_, &pr));
    for (int i = 0; i < n_; ++i) pr[i] -= dinv_[i] * pq[i];
    PetscCall(VecRestoreArray(r_, &pr));
    PetscCall(VecRestoreArrayRead(t3_, &pq));
    const double rho1 = 1.0 / (2.0 * sigma - rho0);
    PetscCall(VecGetArray(t2_, &pd));
    PetscCall(VecGetArray(r_, &pr));
    for (int i = 0; i < n_; ++i) pd[i] = rho1 * rho0 * pd[i] + 2.0 * rho1 / delta * pr[i];
    PetscCall(VecRestoreArray(r_, &pr));
    PetscCall(VecRestoreArray(t2_, &pd));
    rho0 = rho1;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D>
PetscErrorCode IISolver<D>::solve(const double *rhs, double *V, const double *c, const std::int64_t *ids) {
  PetscFunctionBeginUser;
  const double t0 = MPI_Wtime();
  const int n = n_;
  const std::vector<double> &w = hydro_.ii_weights();
  std::vector<double> comp(n), wz(n), st(n);
  const std::string &guess = cfg_.ii_initial_guess;
  PetscCall(KSPSetInitialGuessNonzero(ksp_, guess == "zero" ? PETSC_FALSE : PETSC_TRUE));
  double r0sq = 0, rsq = 0, bsq = 0;
  int its_total = 0, worst_reason = 1;
  // Right-hand sides b = S^T W u + lambda W u of every component first: the tolerance is relative to
  // the whole field, |r_a| <= rtol |b| / sqrt(dim) for each component a, so |r| <= rtol |b|.
  std::vector<std::vector<double>> B(D, std::vector<double>(n));
  double bmax = 0;
  for (int a = 0; a < D; ++a) {
    for (int i = 0; i < n; ++i) comp[i] = rhs[D * i + a], wz[i] = w[i] * comp[i];
    PetscCall(hydro_.ii_ST(wz.data(), st.data()));
    double loc = 0, glob;
    for (int i = 0; i < n; ++i) B[a][i] = st[i] + lambda_at(i) * wz[i], loc += B[a][i] * B[a][i];
    PetscCallMPI(MPI_Allreduce(&loc, &glob, 1, MPI_DOUBLE, MPI_SUM, comm_));
    bmax += glob;
  }
  bmax = std::sqrt(bmax / D);
  PetscCall(KSPSetTolerances(ksp_, rtol_, std::max(atol_, rtol_ * bmax), 1e30, maxit_));
  for (int a = 0; a < D; ++a) {
    for (int i = 0; i < n; ++i) comp[i] = rhs[D * i + a];
    double *pb, *px;
    PetscCall(VecGetArray(b_, &pb));
    std::copy(B[a].begin(), B[a].end(), pb);
    PetscCall(VecRestoreArray(b_, &pb));
    PetscCall(VecGetArray(x_, &px));
    for (int i = 0; i < n; ++i) {
      if (guess == "u") px[i] = comp[i];
      else if (guess == "previous") px[i] = V[D * i + a];
      else if (guess == "zero") px[i] = 0.0;
      else px[i] = comp[i] + 0.02 * c[i] * (hash_uniform(static_cast<std::uint64_t>(ids[i]), 1000 + a) - 0.5);
    }
    PetscCall(VecRestoreArray(x_, &px));
    PetscReal nb, nr0, nr;
    PetscCall(VecNorm(b_, NORM_2, &nb));
    PetscCall(MatMult(A_, x_, r_));
    PetscCall(VecAYPX(r_, -1.0, b_));
    PetscCall(VecNorm(r_, NORM_2, &nr0));
    PetscCall(KSPSolve(ksp_, b_, x_));
    PetscInt its;
    KSPConvergedReason reason;
    PetscCall(KSPGetIterationNumber(ksp_, &its));
    PetscCall(KSPGetConvergedReason(ksp_, &reason));
    PetscCall(MatMult(A_, x_, r_));
    PetscCall(VecAYPX(r_, -1.0, b_));
    PetscCall(VecNorm(r_, NORM_2, &nr));
    its_total += static_cast<int>(its);
    if (reason < 0) worst_reason = static_cast<int>(reason);
    r0sq += nr0 * nr0, rsq += nr * nr, bsq += nb * nb;
    const double *cx;
    PetscCall(VecGetArrayRead(x_, &cx));
    for (int i = 0; i < n; ++i) V[D * i + a] = cx[i];
    PetscCall(VecRestoreArrayRead(x_, &cx));
  }
  // Noise level sigma_V = rms(V - u) / mean c.
  double loc[3] = {0, 0, static_cast<double>(n)}, glob[3];
  for (int i = 0; i < n; ++i) {
    for (int a = 0; a < D; ++a) loc[0] += (V[D * i + a] - rhs[D * i + a]) * (V[D * i + a] - rhs[D * i + a]);
    loc[1] += c ? c[i] : 1.0;
  }
  PetscCallMPI(MPI_Allreduce(loc, glob, 3, MPI_DOUBLE, MPI_SUM, comm_));
  stats_.last_sigma = glob[2] > 0 && glob[1] > 0 ? std::sqrt(glob[0] / glob[2]) / (glob[1] / glob[2]) : 0.0;
  stats_.sigma_max = std::max(stats_.sigma_max, stats_.last_sigma);
  stats_.last_krylov = its_total;
  stats_.last_r0 = std::sqrt(r0sq), stats_.last_r = std::sqrt(rsq);
  stats_.last_rel = bsq > 0 ? std::sqrt(rsq / bsq) : 0.0;
  stats_.max_rel = std::max(stats_.max_rel, stats_.last_rel);
  stats_.last_reason = worst_reason;
  stats_.last_snes = false;
  if (worst_reason < 0) ++stats_.failures;
  ++stats_.solves;
  stats_.krylov += its_total;
  stats_.last_seconds = MPI_Wtime() - t0;
  stats_.seconds += stats_.last_seconds;
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D>
PetscErrorCode IISolver<D>::set_local_lambda(int n, const double *div, const double *curl, const double *c,
                                             const double *H) {
  PetscFunctionBeginUser;
  if (!cfg_.ii_lambda_local) PetscFunctionReturn(PETSC_SUCCESS);
  const double l0 = cfg_.ii_lambda, lc = cfg_.ii_lambda_compression;
  double sum[2] = {0, static_cast<double>(n)}, mx = l0;
  lam_.resize(n);
  for (int i = 0; i < n; ++i) {
    const double a = std::fabs(div[i]), b = std::fabs(curl[i]), den = a + b + 1e-8 * c[i] / H[i];
    const double xi = den > 0 ? a / den : 0.0;
    lam_[i] = l0 + (lc - l0) * xi;
    sum[0] += lam_[i], mx = std::max(mx, lam_[i]);
  }
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, sum, 2, MPI_DOUBLE, MPI_SUM, comm_));
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &mx, 1, MPI_DOUBLE, MPI_MAX, comm_));
  stats_.lambda_mean_sum += sum[1] > 0 ? sum[0] / sum[1] : l0;
  stats_.lambda_max = std::max(stats_.lambda_max, mx);
  ++stats_.lambda_sets;
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode IISolver<D>::smooth(const double *v, double *y) {
  PetscFunctionBeginUser;
  const int n = n_;
  std::vector<double> comp(n), out(n);
  for (int a = 0; a < D; ++a) {
    for (int i = 0; i < n; ++i) comp[i] = v[D * i + a];
    PetscCall(hydro_.ii_S(comp.data(), out.data()));
    for (int i = 0; i < n; ++i) y[D * i + a] = out[i];
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode IISolver<D>::residual(Vec Vv, Vec F) {
  PetscFunctionBeginUser;
  const int n = base_.n;
  const double *v;
  double *f;
  PetscCall(VecGetArrayRead(Vv, &v));
  xt_.resize(static_cast<size_t>(D) * n);
  for (int k = 0; k < D * n; ++k) xt_[k] = base_.x[k] + dt1_ * v[k];
  HydroState s = base_;
  s.x = xt_.data();
  PetscCall(hydro_.ii_setup(s));
  comp_.resize(n), out_.resize(static_cast<size_t>(D) * n);
  std::vector<double> &y = y_;
  y.resize(n);
  for (int a = 0; a < D; ++a) {
    for (int i = 0; i < n; ++i) comp_[i] = v[D * i + a];
    PetscCall(hydro_.ii_S(comp_.data(), y.data()));
    for (int i = 0; i < n; ++i) out_[D * i + a] = y[i];
  }
  PetscCall(VecGetArray(F, &f));
  for (int k = 0; k < D * n; ++k) {
    const double lambda = lambda_at(k / D);
    f[k] = out_[k] + lambda * v[k] - (1.0 + lambda) * u1_[k];
  }
  PetscCall(VecRestoreArray(F, &f));
  PetscCall(VecRestoreArrayRead(Vv, &v));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D>
PetscErrorCode IISolver<D>::solve_implicit(const HydroState &in, double dt, const double *u, double *V,
                                           const double *c) {
  PetscFunctionBeginUser;
  const double t0 = MPI_Wtime();
  const int n = in.n, nl = D * n;
  base_ = in, dt1_ = dt;
  u1_.assign(u, u + nl);
  // Preconditioner: the level-0 operator S(x0) + lambda I, interlaced over the components.
  PetscCall(hydro_.ii_setup(in));
  if (P_) PetscCall(MatDestroy(&P_));
  PetscCheck(!cfg_.ii_lambda_local || static_cast<int>(lam_.size()) == in.n, comm_, PETSC_ERR_PLIB,
             "-ii_lambda_mode compression: lambda_i not set for this state");
  PetscCall(hydro_.ii_assemble(comm_, &P_, D, cfg_.ii_lambda, lam()));
  PetscInt cur = -1;
  if (X_) PetscCall(VecGetLocalSize(X_, &cur));
  int changed = cur != nl ? 1 : 0, any = 0; // collective, as in ensure_size
  PetscCallMPI(MPI_Allreduce(&changed, &any, 1, MPI_INT, MPI_MAX, comm_));
  if (any) {
    if (X_) PetscCall(SNESReset(snes_)); // new local size after a migration
    if (X_) PetscCall(VecDestroy(&X_));
    if (R_) PetscCall(VecDestroy(&R_));
    if (J_) PetscCall(MatDestroy(&J_));
    PetscCall(VecCreateMPI(comm_, nl, PETSC_DETERMINE, &X_));
    PetscCall(VecDuplicate(X_, &R_));
    PetscCall(SNESSetFunction(snes_, R_, snes_residual<D>, this));
    PetscCall(MatCreateSNESMF(snes_, &J_));
  }
  PetscCall(SNESSetJacobian(snes_, J_, P_, MatMFFDComputeJacobian, nullptr));
  double *x;
  PetscCall(VecGetArray(X_, &x));
  for (int k = 0; k < nl; ++k) x[k] = cfg_.ii_initial_guess == "previous" ? V[k] : u[k];
  PetscCall(VecRestoreArray(X_, &x));
  PetscCall(residual(X_, R_));
  PetscReal f0, f1;
  PetscCall(VecNorm(R_, NORM_2, &f0));
  PetscCall(SNESSolve(snes_, nullptr, X_));
  PetscInt its, lits;
  SNESConvergedReason reason;
  PetscCall(SNESGetIterationNumber(snes_, &its));
  PetscCall(SNESGetLinearSolveIterations(snes_, &lits));
  PetscCall(SNESGetConvergedReason(snes_, &reason));
  PetscCall(residual(X_, R_));
  PetscCall(VecNorm(R_, NORM_2, &f1));
  const double *cx;
  PetscCall(VecGetArrayRead(X_, &cx));
  std::copy(cx, cx + nl, V);
  PetscCall(VecRestoreArrayRead(X_, &cx));
  // The frame of the last residual is at x0 + dt V; the next evaluation builds its own.
  double loc[3] = {0, 0, static_cast<double>(n)}, glob[3];
  for (int k = 0; k < nl; ++k) loc[0] += (V[k] - u[k]) * (V[k] - u[k]);
  for (int i = 0; i < n; ++i) loc[1] += c[i];
  PetscCallMPI(MPI_Allreduce(loc, glob, 3, MPI_DOUBLE, MPI_SUM, comm_));
  stats_.last_sigma = glob[2] > 0 && glob[1] > 0 ? std::sqrt(glob[0] / glob[2]) / (glob[1] / glob[2]) : 0.0;
  stats_.sigma_max = std::max(stats_.sigma_max, stats_.last_sigma);
  stats_.last_newton = static_cast<int>(its);
  stats_.newton += its;
  stats_.newton_max = std::max(stats_.newton_max, static_cast<int>(its));
  stats_.last_krylov = static_cast<int>(lits);
  stats_.krylov += lits;
  stats_.last_r0 = f0, stats_.last_r = f1;
  stats_.last_rel = f0 > 0 ? f1 / f0 : 0.0;
  stats_.max_rel = std::max(stats_.max_rel, stats_.last_rel);
  stats_.last_reason = static_cast<int>(reason);
  stats_.last_snes = true;
  if (reason < 0) ++stats_.failures;
  ++stats_.solves;
  stats_.last_seconds = MPI_Wtime() - t0;
  stats_.seconds += stats_.last_seconds;
  PetscFunctionReturn(PETSC_SUCCESS);
}

template class IISolver<1>;
template class IISolver<2>;
template class IISolver<3>;

} // namespace sph
