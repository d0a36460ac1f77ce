#pragma once
// Simulation<D>: one run of a scene. It owns the run's state (run_state.hpp) and its parts, creates
// the integrator (integrators.cpp) and drives the run loop (loop.cpp); the parts do the rest. Internal
// to the executable; the public entry point is sph/simulation.hpp.
#include "io/run_output.hpp"
#include "io/run_summary.hpp"
#include "run/rhs_driver.hpp"
#include "run/run_restart.hpp"
#include "run/run_setup.hpp"
#include "run/run_state.hpp"
#include "run/run_stops.hpp"

namespace sph {
namespace run_detail {

template <int D> class Simulation : RunContext {
public:
  Simulation(MPI_Comm comm, const Config &cfg, const Scene &scene)
      : RunContext(comm, cfg, scene), state_(comm, cfg, scene), setup_(state_), restart_(state_), rhs_(state_),
        out_(state_), summary_(state_), stops_(state_) {
    state_.setup = &setup_, state_.restart = &restart_, state_.rhs = &rhs_, state_.out = &out_;
    state_.summary = &summary_, state_.stops = &stops_, state_.sim = this;
  }
  PetscErrorCode setup() { return setup_.setup(); }
  PetscErrorCode run();
  PetscErrorCode bench();
  PetscErrorCode create_integrator();
  PetscErrorCode measure_tolerance_scales();
  PetscErrorCode banner();
  PetscErrorCode progress(bool force);

private:
  static PetscErrorCode rhs_callback(TS, PetscReal t, Vec U, Vec F, void *ctx) {
    return static_cast<Simulation *>(ctx)->rhs_.evaluate(U, F, t);
  }
  static PetscErrorCode drift_callback(void *ctx, Vec U, PetscReal dt, PetscScalar *vd) {
    const RunState<D> &r = static_cast<Simulation *>(ctx)->state_;
    return r.ii->drift({r.step, r.t}, r.n, U, vd, dt);
  }
  static PetscErrorCode sundials_callback(void *ctx, double t, Vec U, Vec F, int part) {
    return static_cast<Simulation *>(ctx)->rhs_.evaluate(U, F, t, part);
  }
  static PetscErrorCode block_rhs(void *ctx, PetscReal t, Vec W, Vec F, const char *active, const double *since,
                                  const double *before, double *dt_own) {
    return static_cast<Simulation *>(ctx)->rhs_.evaluate_active(W, F, t, active, since, before, dt_own);
  }
  static PetscErrorCode block_neighbour_min(void *ctx, const double *value, double *out) {
    return static_cast<Simulation *>(ctx)->state_.hydro.neighbour_min(value, out);
  }
  PetscErrorCode create_ts();
  PetscErrorCode setup_block(TS ts);
  PetscErrorCode tolerance_vector(double atol, Vec *out) const;
  // The run loop's parts (loop.cpp), in the order of a step.
  PetscErrorCode start_run(double eps);
  void install_stop_signals();
  PetscErrorCode explicit_bound(double *bound);
  PetscErrorCode finish_step(const StepRequest &req, const StepResult &res);
  PetscErrorCode predicted_rows(const StepRequest &req, double eps);
  PetscErrorCode relax_step();
  PetscErrorCode reorganise_after_step(bool switch_updates, double eps);
  PetscErrorCode outputs_after_step(double eps, double step_start, bool *stopped);

  RunState<D> state_; // first: the parts below are built on it
  RunState<D> &r_ = state_;
  RunSetup<D> setup_;
  RunRestart<D> restart_;
  RhsDriver<D> rhs_;
  RunOutput<D> out_;
  RunSummary<D> summary_;
  RunStops<D> stops_;
};

} // namespace run_detail
} // namespace sph
