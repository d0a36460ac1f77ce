#pragma once
// The ways a run stops before its end (stops.cpp): a wall-time limit or a signal (with a checkpoint),
// a step too small, a non-finite state, a velocity-separation solve that did not converge -- each
// with one line naming the cause and, for a failure, a diagnostic snapshot.
#include "run/run_state.hpp"

namespace sph {
namespace run_detail {

template <int D> class RunStops : RunContext {
public:
  explicit RunStops(RunState<D> &r) : RunContext(r.comm, r.cfg, r.scene), r_(r) {}
  /// After the set-up and after every step: a solve that did not converge since the last check stops
  /// the run with a diagnostic snapshot, or with -ii_on_divergence continue is reported once.
  PetscErrorCode check_ii_failure();
  /// Stops with a diagnostic snapshot when the step falls below -ts_dt_min or, without it, when an
  /// explicit bound cannot advance the run.
  PetscErrorCode check_dt_min(double dt, const char *constraint);
  /// Without -ts_dt_min: stops with a diagnostic snapshot when an adaptive step falls below
  /// kCollapse times the explicit bound.
  PetscErrorCode check_collapse(double dt, double bound);
  static constexpr double kCollapse = 1e-10;
  /// -wall_time_limit and the stop signals: true when the run must stop now (collective).
  PetscErrorCode stop_requested(double step_wall, std::string *why);
  /// Writes a checkpoint, the time series and the summary, and says how to continue.
  PetscErrorCode stop_early(const std::string &why);
  PetscErrorCode first_bad_particle(const double *u, bool with_u, long long *gid, double *u_bad);
  std::string remedy() const;
  PetscErrorCode stop_nonfinite(long long id, double t);
  /// In-run failure: writes failure.h5 (the derived fields of the last evaluation) and stops with
  /// "<message>; diagnostic snapshot DIR/failure.h5" (printf-style message).
  PetscErrorCode stop_with_snapshot(const char *format, ...) __attribute__((format(printf, 2, 3)));

private:
  RunState<D> &r_;
};

} // namespace run_detail
} // namespace sph
