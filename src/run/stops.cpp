// Stopping: in-run failures with a diagnostic snapshot, step-size collapse, wall-time and signals.
#include "run/simulation_impl.hpp"

namespace sph {
namespace run_detail {

template <int D> PetscErrorCode RunStops<D>::check_collapse(double dt, double bound) {
  PetscFunctionBeginUser;
  // Without -ts_dt_min an adaptive method whose error or nonlinear convergence test cannot be met
  // (e.g. an implicit solve asked for a residual reduction the right-hand side's noise floor does not
  // allow) would shrink the step for ever.
  if (cfg_.ts_dt_min > 0 || !(dt < kCollapse * bound)) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(
      stop_with_snapshot("the adaptive time step collapsed to %g at t = %g (step %lld), %g of the explicit "
                         "bound %g: the integrator cannot meet its tolerances (loosen them, or its "
                         "nonlinear solver's; -ts_dt_min sets this floor)",
                         dt, r_.t, r_.step, kCollapse, bound));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode RunStops<D>::stop_with_snapshot(const char *format, ...) {
  PetscFunctionBeginUser;
  char why[512];
  va_list args;
  va_start(args, format);
  PetscCall(PetscVSNPrintf(why, sizeof why, format, nullptr, args)); // PETSc's %g, as SETERRQ formats it
  va_end(args);
  PetscCall(r_.out->write_output(Output::Failure));
  SETERRQ(comm_, PETSC_ERR_NOT_CONVERGED, "%s; diagnostic snapshot %s/failure.h5", why,
          cfg_.output_dir.c_str());
}

template <int D> PetscErrorCode RunStops<D>::check_dt_min(double dt, const char *constraint) {
  PetscFunctionBeginUser;
  // Without -ts_dt_min an explicit bound that cannot advance the run stops it too: zero, not finite, or
  // below kCollapse of the largest so far (e.g. an unsoftened point mass with a particle on it). An
  // adaptive step's own floor is check_collapse's.
  const bool floor_set = cfg_.ts_dt_min > 0;
  if (floor_set && dt >= cfg_.ts_dt_min) PetscFunctionReturn(PETSC_SUCCESS);
  if (!floor_set &&
      (!std::strcmp(constraint, "adapt") || (dt > kCollapse * r_.bound_max && std::isfinite(dt)))) {
    if (std::strcmp(constraint, "adapt")) r_.bound_max = std::max(r_.bound_max, dt);
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  // The particle that sets the constraint (smallest local bound, then the global minimum).
  const int which = !std::strcmp(constraint, "cfl") ? 0 : !std::strcmp(constraint, "energy") ? 1
                    : !std::strcmp(constraint, "force") ? 2 : -1;
  const HydroStats &hs = r_.hydro.stats();
  struct {
    double v;
    int rank;
  } loc = {which >= 0 ? hs.dt_local_min[which] : 0.0, rank_}, glob;
  PetscCallMPI(MPI_Allreduce(&loc, &glob, 1, MPI_DOUBLE_INT, MPI_MINLOC, comm_));
  double info[4] = {-1, 0, 0, 0};
  if (which >= 0 && rank_ == glob.rank && hs.dt_argmin[which] >= 0 && hs.dt_argmin[which] < r_.n) {
    std::int64_t *id;
    const double *u;
    PetscCall(r_.parts.get_ids(&id));
    PetscCall(VecGetArrayRead(r_.U, &u));
    const int i = hs.dt_argmin[which];
    info[0] = static_cast<double>(id[i]);
    for (int a = 0; a < D; ++a) info[1 + a] = u[D * i + a];
    PetscCall(VecRestoreArrayRead(r_.U, &u));
    PetscCall(r_.parts.restore_ids(&id));
  }
  PetscCallMPI(MPI_Bcast(info, 4, MPI_DOUBLE, glob.rank, comm_));
  char where[160] = "";
  if (info[0] >= 0)
    std::snprintf(where, sizeof where, ", set by particle id %lld at (%g, %g, %g)", static_cast<long long>(info[0]),
                  info[1], info[2], info[3]);
  if (floor_set)
    PetscCall(
        stop_with_snapshot("-ts_dt_min %g: the time step fell to %g at t = %g (step %lld; constraint: %s%s)",
                           cfg_.ts_dt_min, dt, r_.t, r_.step, constraint, where));
  if (!std::isfinite(dt))
    PetscCall(
        stop_with_snapshot("the time step bound is %g at t = %g (step %lld; constraint: %s%s): no finite "
                           "step (are the sound speeds and accelerations all zero, or not finite?)",
                           dt, r_.t, r_.step, constraint, where));
  PetscCall(
      stop_with_snapshot("the time step fell to %g at t = %g (step %lld; constraint: %s%s), below %g of "
                         "the largest so far (%g): the run cannot advance (-ts_dt_min sets this floor)",
                         dt, r_.t, r_.step, constraint, where, kCollapse, r_.bound_max));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// A particle whose position or velocity is not finite or, with with_u, whose u is not positive: each
/// rank's first, and of those the largest id; -1 if none. u_bad: its u, from the rank that holds it.
/// Collective.
template <int D>
PetscErrorCode RunStops<D>::first_bad_particle(const double *u, bool with_u, long long *gid,
                                                 double *u_bad) {
  PetscFunctionBeginUser;
  long long bad_id = -1;
  double bad_u = 0;
  int bad = -1;
  // Fast path: x * 0 is NaN exactly for a non-finite x, and the sum of those is NaN iff one is; u's
  // smallest value decides the rest. The search below finds the particle only when needed.
  double zero = 0, u_min = std::numeric_limits<double>::infinity();
  const int ne = (with_u ? 2 * D + 1 : 2 * D) * r_.n;
#pragma omp simd reduction(+ : zero)
  for (int e = 0; e < ne; ++e) zero += u[e] * 0.0;
  if (with_u)
#pragma omp simd reduction(min : u_min)
    for (int i = 0; i < r_.n; ++i) u_min = std::min(u_min, u[2 * D * r_.n + i]);
  const bool clean = zero == 0.0 && (!with_u || u_min > 0);
  for (int i = 0; i < r_.n && bad < 0 && !clean; ++i) {
    bool ok = !with_u || u[2 * D * r_.n + i] > 0;
    for (int a = 0; a < D; ++a)
      ok = ok && std::isfinite(u[D * i + a]) && std::isfinite(u[D * r_.n + D * i + a]);
    if (!ok) bad = i;
  }
  if (bad >= 0) { // the ids only when needed
    std::int64_t *id;
    PetscCall(r_.parts.get_ids(&id));
    bad_id = id[bad], bad_u = u[2 * D * r_.n + bad];
    PetscCall(r_.parts.restore_ids(&id));
  }
  PetscCallMPI(MPI_Allreduce(&bad_id, gid, 1, MPI_LONG_LONG, MPI_MAX, comm_));
  *u_bad = bad_u;
  if (*gid >= 0) {
    int me = bad_id == *gid ? rank_ : size_, owner; // the rank that holds the particle says its u
    PetscCallMPI(MPI_Allreduce(&me, &owner, 1, MPI_INT, MPI_MIN, comm_));
    PetscCallMPI(MPI_Bcast(u_bad, 1, MPI_DOUBLE, owner, comm_));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// What to change when a step broke the state.
template <int D> std::string RunStops<D>::remedy() const {
  const char *more = formulation_module(cfg_.formulation).cold_gas_remedy;
  return std::string(cfg_.ts_fixed_dt > 0 ? "lower -ts_fixed_dt" : "lower -cfl / -cfl_energy") + (more ? more : "");
}

template <int D> PetscErrorCode RunStops<D>::stop_nonfinite(long long id, double t) {
  PetscFunctionBeginUser;
  PetscCall(
      stop_with_snapshot("particle id %lld has a non-finite position or velocity at t = %g (step %lld): %s",
                         id, t, r_.step, remedy().c_str()));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode RunStops<D>::stop_requested(double step_wall, std::string *why) {
  PetscFunctionBeginUser;
  // 0: go on; 1: the wall-clock limit (rank 0's clock decides for all); 100 + n: signal n on some rank.
  r_.step_wall_max = std::max(r_.step_wall_max, step_wall);
  int code = g_stop_signal ? 100 + static_cast<int>(g_stop_signal) : 0;
  // Stop while the next step and a checkpoint still fit (twice the longest step and write so far).
  if (!code && cfg_.wall_time_limit > 0 && rank_ == 0 &&
      MPI_Wtime() - r_.wall_start + 2 * (r_.step_wall_max + r_.output_wall_max) >= cfg_.wall_time_limit)
    code = 1;
  int all;
  PetscCallMPI(MPI_Allreduce(&code, &all, 1, MPI_INT, MPI_MAX, comm_));
  why->clear();
  char limit[64];
  std::snprintf(limit, sizeof limit, "-wall_time_limit %g s", cfg_.wall_time_limit);
  if (all == 1)
    *why = limit;
  else if (all > 100)
    *why = all - 100 == SIGUSR1 ? "SIGUSR1" : all - 100 == SIGTERM ? "SIGTERM" : "a signal";
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode RunStops<D>::stop_early(const std::string &why) {
  PetscFunctionBeginUser;
  PetscCall(r_.out->write_timeseries());
  PetscCall(r_.out->write_output(Output::Checkpoint));
  PetscCall(r_.sim->progress(true));
  r_.stopped = Json::object();
  r_.stopped_early = true;
  r_.stopped.set("reason", why);
  r_.stopped.set("t", r_.t);
  r_.stopped.set("step", static_cast<long long>(r_.step));
  r_.stopped.set("restart", r_.checkpoints.back());
  PetscCall(r_.summary->write_summary());
  PetscCall(PetscPrintf(comm_, "stopped at t = %g, step %lld (%s): continue with -restart %s\n", r_.t, r_.step,
                        why.c_str(), r_.checkpoints.back().c_str()));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// A velocity-separation solve that did not converge since the last check stops the run with a
/// diagnostic snapshot, or with -ii_on_divergence continue is reported once.
template <int D> PetscErrorCode RunStops<D>::check_ii_failure() {
  PetscFunctionBeginUser;
  std::string why;
  if (r_.ii) PetscCall(r_.ii->take_failure(&why));
  if (why.empty()) PetscFunctionReturn(PETSC_SUCCESS);
  if (!cfg_.ii_continue_on_divergence)
    PetscCall(stop_with_snapshot("%s (a larger -ii_lambda, -ii_ksp_max_it / -ii_snes_max_it, or "
                                 "-ii_on_divergence continue)",
                                 why.c_str()));
  if (!r_.ii_failure_warned)
    PetscCall(PetscPrintf(comm_,
                          "sph: warning: %s; going on (-ii_on_divergence continue): failed solves are "
                          "counted in summary.json, velocity_separation.failures\n",
                          why.c_str()));
  r_.ii_failure_warned = true;
  PetscFunctionReturn(PETSC_SUCCESS);
}

template class RunStops<1>;
template class RunStops<2>;
template class RunStops<3>;

} // namespace run_detail
} // namespace sph
