// The velocity separation as a run drives it (include/sph/ii_run.hpp): the solves, the drift, the
// record, the failure check's message and the summary section.
#include "sph/ii_run.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>

namespace sph {

template <int D>
IIRun<D>::IIRun(MPI_Comm comm, const Config &cfg, Hydro<D> &hydro, Particles &parts)
    : comm_(comm), cfg_(cfg), hydro_(hydro), parts_(parts) {
  MPI_Comm_rank(comm_, &rank_);
}

template <int D> PetscErrorCode IIRun<D>::create(bool append) {
  PetscFunctionBeginUser;
  solver_ = std::make_unique<IISolver<D>>(comm_, cfg_, hydro_);
  PetscCall(solver_->create());
  header_ = append;
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D>
PetscErrorCode IIRun<D>::solve(RunMoment when, int n, const double *x, const double *rhs, const double *u,
                               const double *m, const double *H, const double *c, const double *div,
                               const double *curl, double *out) {
  PetscFunctionBeginUser;
  HydroState s;
  s.n = n, s.x = x, s.v = rhs, s.u = u, s.m = m, s.H = const_cast<double *>(H);
  std::int64_t *id;
  PetscCall(solver_->set_local_lambda(n, div, curl, c, H));
  PetscCall(solver_->setup(s));
  PetscCall(parts_.get_ids(&id));
  PetscErrorCode ierr = solver_->solve(rhs, out, c, id);
  PetscCall(parts_.restore_ids(&id));
  PetscCall(ierr);
  PetscCall(record(when));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode IIRun<D>::drift(RunMoment when, int n, Vec U, PetscScalar *vd, double dt) {
  PetscFunctionBeginUser;
  const double *u;
  double *m, *H, *c, *V, *div, *curl;
  PetscCall(VecGetArrayRead(U, &u));
  PetscCall(parts_.get(field::mass, &m));
  PetscCall(parts_.get(field::H, &H));
  PetscCall(parts_.get(field::sound_speed, &c));
  PetscCall(parts_.get(field::div_v, &div));
  PetscCall(parts_.get(field::curl_v, &curl));
  PetscCall(parts_.get(field::ii_velocity, &V));
  PetscErrorCode ierr;
  if (cfg_.ii_level == 1 && dt > 0) {
    HydroState s;
    s.n = n, s.x = u, s.v = u + D * n, s.u = u + 2 * D * n, s.m = m, s.H = H;
    ierr = solver_->set_local_lambda(n, div, curl, c, H);
    if (!ierr) ierr = solver_->solve_implicit(s, dt, u + D * n, V, c);
    if (!ierr) ierr = record(when);
  } else {
    ierr = solve(when, n, u, u + D * n, u + 2 * D * n, m, H, c, div, curl, V);
  }
  if (!ierr && vd) std::copy(V, V + D * n, vd);
  PetscCall(parts_.restore(field::ii_velocity, &V));
  PetscCall(parts_.restore(field::curl_v, &curl));
  PetscCall(parts_.restore(field::div_v, &div));
  PetscCall(parts_.restore(field::sound_speed, &c));
  PetscCall(parts_.restore(field::H, &H));
  PetscCall(parts_.restore(field::mass, &m));
  PetscCall(VecRestoreArrayRead(U, &u));
  PetscCall(ierr);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// One row of output_dir/ii_solver.csv per solve: the solver record of issue 6 (rows of the set-up
/// solves wait until the run has its output directory).
template <int D> PetscErrorCode IIRun<D>::record(RunMoment when) {
  PetscFunctionBeginUser;
  const IIStats &st = solver_->stats();
  if (st.last_reason < 0 && failure_.empty()) { // the reason is collective: the same on every rank
    char why[384];
    std::snprintf(
        why, sizeof why,
        "the velocity-separation solve did not converge at t = %g (after %lld steps): %s %s after %d %s, "
        "relative residual %.3g",
        when.t, when.step, st.last_snes ? "SNES" : "KSP",
        st.last_snes ? SNESConvergedReasons[st.last_reason] : KSPConvergedReasons[st.last_reason],
        st.last_snes ? st.last_newton : st.last_krylov,
        st.last_snes ? "Newton iterations" : D > 1 ? "Krylov iterations over its component solves" : "Krylov iterations",
        st.last_rel);
    failure_ = why;
  }
  if (rank_ != 0) PetscFunctionReturn(PETSC_SUCCESS);
  char buf[256];
  std::snprintf(buf, sizeof buf, "%lld,%.12g,%d,%d,%.6e,%.6e,%.6e,%.6e,%.6e,%d\n", when.step, when.t, st.last_newton,
                st.last_krylov, st.last_r0, st.last_r, st.last_rel, st.last_seconds, st.last_sigma, st.last_reason);
  rows_ += buf;
  if (!noise_warned_ && st.last_sigma > 1) {
    // Per mode of S with eigenvalue s the level-0 solve gives V = (s + lambda)/(s^2 + lambda) u, largest
    // at s = sqrt(lambda^2 + lambda) - lambda: particle-scale modes are amplified by up to that gain.
    const double lam = cfg_.ii_lambda, s = std::sqrt(lam * lam + lam) - lam, gain = (s + lam) / (s * s + lam);
    PetscCall(
        PetscPrintf(PETSC_COMM_SELF,
                    "sph: warning: t = %g: sigma_V = rms(V - u)/c = %.2f > 1: the particle velocities depart "
                    "from the fluid velocity by more than the sound speed (the solve amplifies modes of S up "
                    "to %.2fx at -ii_lambda %g); a larger -ii_lambda keeps V closer to u\n",
                    when.t, st.last_sigma, gain, lam));
    noise_warned_ = true;
  }
  PetscCall(write_rows());
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Appends the solver records not yet written to output_dir/ii_solver.csv (rank 0, once the run has
/// its output directory).
template <int D> PetscErrorCode IIRun<D>::write_rows() {
  PetscFunctionBeginUser;
  if (rank_ != 0 || dir_.empty() || rows_.empty()) PetscFunctionReturn(PETSC_SUCCESS);
  const std::string path = dir_ + "/ii_solver.csv";
  std::ofstream out(path, header_ ? std::ios::app : std::ios::trunc);
  if (!header_) out << "step,time,newton,krylov,residual_initial,residual_final,residual_relative,seconds,sigma_V,reason\n";
  header_ = true;
  out << rows_;
  rows_.clear();
  PetscCheck(out.good(), PETSC_COMM_SELF, PETSC_ERR_FILE_WRITE, "cannot write %s", path.c_str());
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode IIRun<D>::set_output_dir(const std::string &dir) {
  PetscFunctionBeginUser;
  dir_ = dir;
  PetscCall(write_rows());
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode IIRun<D>::take_failure(std::string *why) {
  PetscFunctionBeginUser;
  *why = failure_;
  failure_.clear();
  if (!why->empty()) PetscCall(write_rows()); // the set-up solves' records too
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// summary.json's "velocity_separation": the scheme's settings and its solver record.
template <int D> void IIRun<D>::summary(Json &v, Json &m) const {
  const IIStats &st = solver_->stats();
  v.set("scheme", "ii");
  v.set("level", cfg_.ii_level);
  v.set("form", cfg_.ii_mass_matrix ? "mass_matrix" : "filter");
  v.set("lambda", cfg_.ii_lambda);
  v.set("lambda_mode", cfg_.ii_lambda_local ? "compression" : "constant");
  if (cfg_.ii_lambda_local) {
    v.set("lambda_compression", cfg_.ii_lambda_compression);
    v.set("lambda_local_mean", st.lambda_sets > 0 ? st.lambda_mean_sum / st.lambda_sets : cfg_.ii_lambda);
    v.set("lambda_local_max", st.lambda_max);
  }
  v.set("operator", cfg_.ii_assembled ? "assembled" : "shell");
  v.set("preconditioner", cfg_.ii_preconditioner);
  v.set("initial_guess", cfg_.ii_initial_guess);
  v.set("thermal", cfg_.ii_thermal_particle ? "particle" : "fluid");
  v.set("solves", st.solves);
  v.set("krylov_iterations", st.krylov);
  v.set("newton_iterations", st.newton);
  v.set("newton_per_solve", st.solves > 0 ? static_cast<double>(st.newton) / st.solves : 0.0);
  v.set("newton_max", st.newton_max);
  v.set("krylov_per_solve", st.solves > 0 ? static_cast<double>(st.krylov) / st.solves : 0.0);
  v.set("failures", st.failures);
  v.set("residual_relative_max", st.max_rel);
  v.set("residual_relative_last", st.last_rel);
  v.set("sigma_V_last", st.last_sigma);
  v.set("sigma_V_max", st.sigma_max);
  v.set("seconds", st.seconds);
  m.set("velocity_separation", "ii");
}

template class IIRun<1>;
template class IIRun<2>;
template class IIRun<3>;

} // namespace sph
