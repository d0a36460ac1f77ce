#pragma once
// The right-hand side dU/dt = F(t, U) as the integrators call it (rhs.cpp): the hydrodynamics, the
// external gravity, the velocity separation's solves, fixed particles, the switches' updates after a
// step, and the run's totals.
#include "run/run_state.hpp"

namespace sph {
namespace run_detail {

template <int D> class RhsDriver : RunContext {
public:
  explicit RhsDriver(RunState<D> &r) : RunContext(r.comm, r.cfg, r.scene), r_(r) {}
  /// part: 0 everything, 1 all but the external gravity, 2 the external gravity only (IMEX split).
  PetscErrorCode evaluate(Vec U, Vec F, double t, int part = 0);
  /// -ts_type kdk_block (sph/kdk_block.hpp): the particles with active[i] only; each one's own step
  /// bound into dt_own (hydro, gravity, or -ts_fixed_dt); since and before: the lengths of its
  /// current and previous steps, for its support radius's prediction.
  PetscErrorCode evaluate_active(Vec W, Vec F, double t, const char *active, const double *since,
                                 const double *before, double *dt_own);
  /// External gravity: adds its accelerations for positions x (owned particles), returns the
  /// force time-step bound of the total accelerations.
  void body_force(const double *x, double *acc, const double *H, double *dt_bound, double *dt_each = nullptr) const;
  double potential(const double *x) const;
  PetscErrorCode post_step(bool wrap_periodic, bool *need_migrate, bool *changed);
  /// -test_inject_nan: u of the particle with this id (on whichever rank holds it) becomes NaN.
  PetscErrorCode inject_nan(long long id);
  PetscErrorCode totals(Totals *t);
  PetscErrorCode update_switches(double dt);
  /// -sph_regularise shift, after a step (sph/regularise.hpp): the particles moved and their u and v
  /// corrected, in the state vector U.
  PetscErrorCode shift_particles();

private:
  PetscErrorCode implicit_gravity(Vec U, Vec F);
  PetscErrorCode check_block_frame(Vec W, Vec F, double t);
  PetscErrorCode predict_support_radii(double t, double *H, const double *div);
  /// The disorder measure of this evaluation's arrangement (r_.disorder_e0: rms over the fluid of the E0
  /// error, Hydro::e0_errors), when the step lands on a time series row (r_.want_disorder).
  PetscErrorCode measure_disorder();
  PetscErrorCode hold_fixed(double *f, const HydroOutput &out);
  RunState<D> &r_;
  struct Active { // an evaluate_active call's arguments, for evaluate
    const char *active = nullptr;
    const double *since = nullptr, *before = nullptr;
    double *dt_own = nullptr;
  } act_;
};

} // namespace run_detail
} // namespace sph
