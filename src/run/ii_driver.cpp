// The Imaeda-Inutsuka velocity separation as the run drives it: the solves, the drift, the record.
#include "run/simulation_impl.hpp"

namespace sph {
namespace run_detail {

template <int D>
PetscErrorCode Simulation<D>::ii_solve(const double *x, const double *rhs, const double *u, const double *m,
                                       const double *H, const double *c, const double *div, const double *curl,
                                       double *out) {
  PetscFunctionBeginUser;
  HydroState s;
  s.n = n_, s.x = x, s.v = rhs, s.u = u, s.m = m, s.H = const_cast<double *>(H);
  std::int64_t *id;
  PetscCall(ii_->set_local_lambda(n_, div, curl, c, H));
  PetscCall(ii_->setup(s));
  PetscCall(parts_.get_ids(&id));
  PetscErrorCode ierr = ii_->solve(rhs, out, c, id);
  PetscCall(parts_.restore_ids(&id));
  PetscCall(ierr);
  PetscCall(ii_record());
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode Simulation<D>::ii_drift(Vec U, PetscScalar *vd, double dt) {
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
    s.n = n_, s.x = u, s.v = u + D * n_, s.u = u + 2 * D * n_, s.m = m, s.H = H;
    ierr = ii_->set_local_lambda(n_, div, curl, c, H);
    if (!ierr) ierr = ii_->solve_implicit(s, dt, u + D * n_, V, c);
    if (!ierr) ierr = ii_record();
  } else {
    ierr = ii_solve(u, u + D * n_, u + 2 * D * n_, m, H, c, div, curl, V);
  }
  if (!ierr && vd) std::copy(V, V + D * n_, vd);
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
template <int D> PetscErrorCode Simulation<D>::ii_record() {
  PetscFunctionBeginUser;
  const IIStats &st = ii_->stats();
  if (st.last_reason < 0 && ii_failure_.empty()) { // the reason is collective: the same on every rank
    char why[384];
    std::snprintf(
        why, sizeof why,
        "the velocity-separation solve did not converge at t = %g (after %lld steps): %s %s after %d %s, "
        "relative residual %.3g",
        t_, step_, st.last_snes ? "SNES" : "KSP",
        st.last_snes ? SNESConvergedReasons[st.last_reason] : KSPConvergedReasons[st.last_reason],
        st.last_snes ? st.last_newton : st.last_krylov,
        st.last_snes ? "Newton iterations" : "Krylov iterations", st.last_rel);
    ii_failure_ = why;
  }
  if (rank_ != 0) PetscFunctionReturn(PETSC_SUCCESS);
  char buf[256];
  std::snprintf(buf, sizeof buf, "%lld,%.12g,%d,%d,%.6e,%.6e,%.6e,%.6e,%.6e,%d\n", step_, t_, st.last_newton,
                st.last_krylov, st.last_r0, st.last_r, st.last_rel, st.last_seconds, st.last_sigma, st.last_reason);
  ii_rows_ += buf;
  if (!ii_noise_warned_ && st.last_sigma > 1) {
    // Per mode of S with eigenvalue s the level-0 solve gives V = (s + lambda)/(s^2 + lambda) u, largest
    // at s = sqrt(lambda^2 + lambda) - lambda: particle-scale modes are amplified by up to that gain.
    const double lam = cfg_.ii_lambda, s = std::sqrt(lam * lam + lam) - lam, gain = (s + lam) / (s * s + lam);
    PetscCall(
        PetscPrintf(PETSC_COMM_SELF,
                    "sph: warning: t = %g: sigma_V = rms(V - u)/c = %.2f > 1: the particle velocities depart "
                    "from the fluid velocity by more than the sound speed (the solve amplifies modes of S up "
                    "to %.2fx at -ii_lambda %g); a larger -ii_lambda keeps V closer to u\n",
                    t_, st.last_sigma, gain, lam));
    ii_noise_warned_ = true;
  }
  PetscCall(ii_write_rows());
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Appends the solver records not yet written to output_dir/ii_solver.csv (rank 0, once the run has
/// its output directory).
template <int D> PetscErrorCode Simulation<D>::ii_write_rows() {
  PetscFunctionBeginUser;
  if (rank_ != 0 || !dirs_ready_ || ii_rows_.empty()) PetscFunctionReturn(PETSC_SUCCESS);
  const std::string path = cfg_.output_dir + "/ii_solver.csv";
  std::ofstream out(path, ii_header_ ? std::ios::app : std::ios::trunc);
  if (!ii_header_) out << "step,time,newton,krylov,residual_initial,residual_final,residual_relative,seconds,sigma_V,reason\n";
  ii_header_ = true;
  out << ii_rows_;
  ii_rows_.clear();
  PetscCheck(out.good(), PETSC_COMM_SELF, PETSC_ERR_FILE_WRITE, "cannot write %s", path.c_str());
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode Simulation<D>::check_ii_failure() {
  PetscFunctionBeginUser;
  if (ii_failure_.empty()) PetscFunctionReturn(PETSC_SUCCESS);
  const std::string why = ii_failure_;
  ii_failure_.clear();
  PetscCall(ii_write_rows()); // the set-up solves' records too
  if (!cfg_.ii_continue_on_divergence)
    PetscCall(stop_with_snapshot("%s (a larger -ii_lambda, -ii_ksp_max_it / -ii_snes_max_it, or "
                                 "-ii_on_divergence continue)",
                                 why.c_str()));
  if (!ii_failure_warned_)
    PetscCall(PetscPrintf(comm_,
                          "sph: warning: %s; going on (-ii_on_divergence continue): failed solves are "
                          "counted in summary.json, velocity_separation.failures\n",
                          why.c_str()));
  ii_failure_warned_ = true;
  PetscFunctionReturn(PETSC_SUCCESS);
}

template class Simulation<1>;
template class Simulation<2>;
template class Simulation<3>;

} // namespace run_detail
} // namespace sph
