#pragma once
// The run loop's one interface to a time integrator (DESIGN §7): a PETSc TS (kdk or any of PETSc's
// types, TsStepper) or a SUNDIALS method (SundialsStepper, sph/sundials.hpp). The loop chooses the
// step from the explicit bounds and the output times, asks the stepper to take it and reads back
// what happened; it never asks which integrator it is talking to.
#include <petscts.h>

#include <string>

#include "sph/common.hpp"
#include "sph/json.hpp"

namespace sph {

/// One step the loop asks for.
struct StepRequest {
  double t = 0;         // the time the step starts from
  double dt = 0;        // the step the loop chose (explicit bound, proposal, output landing)
  double bound = 0;     // the explicit bound (CFL, energy, force, gravity or a fixed step)
  double target = 0;    // the next output, diagnostics or end time: no step passes it
  double eps = 0;       // the loop's time tolerance
  bool landing = false; // dt was cut to land on target
  bool adaptive = false;
};

/// What the step did.
struct StepResult {
  double t = 0;              // the time reached
  std::string failure;       // non-empty: the method could not take the step, and why
  double next_dt = 0;        // > 0: the step the method proposes next (an adaptive TS)
  bool shortened = false;    // the method's own error control may have cut the step: check it
  bool reason_adapt = false; // ... and the step is then named "adapt" in the progress line
};

class Stepper {
public:
  virtual ~Stepper() = default;
  /// For the banner: "TS kdk", "ARKODE ERK (...)".
  virtual std::string describe() const = 0;
  /// Whether the method chooses its own steps (an adaptive TSAdapt, or adaptive SUNDIALS).
  virtual PetscErrorCode adaptive(bool *adaptive) const = 0;
  /// Whether the loop should ask for the method's proposed step (next_dt) when it is shorter than
  /// the explicit bound (a TS adapts between steps; SUNDIALS inside its step, up to the bound).
  virtual bool follows_proposal() const = 0;
  virtual PetscErrorCode advance(const StepRequest &req, StepResult *res) = 0;
  /// Whether a change of the state between steps costs the method a restart (SUNDIALS keeps its
  /// own copy and history), so that the loop changes it only when it must (wrapping periodic
  /// coordinates when the particles are reorganised or written anyway).
  virtual bool changes_restart() const = 0;
  /// The state was changed outside the method at time t.
  virtual PetscErrorCode state_changed(double t) = 0;
  /// The loop set the time to t (landed exactly on an output time) before the particles are
  /// reorganised.
  virtual PetscErrorCode set_time(double t) = 0;
  /// Monitors after each step and at the start (TSMonitor: -ts_monitor and the others).
  virtual PetscErrorCode monitor() = 0;
  /// At the end of the run (-ts_view, as TSSolve does).
  virtual PetscErrorCode view() = 0;
  /// summary.json's "integrator" block and the method's entry in "method".
  virtual PetscErrorCode summary(Json &integrator, Json &method) const = 0;
  /// The TS behind the stepper, if there is one (kdk's cached derivative travels with it).
  virtual TS ts() const { return nullptr; }
  /// Whether the method chooses every step itself (block time steps: the step to the next end of a
  /// particle's step, its cycle planned to end at target); then *dt, and whether it lands on target.
  virtual PetscErrorCode own_step(double target, bool *owns, double *dt, bool *lands) {
    (void)target, (void)dt, (void)lands;
    *owns = false;
    return PETSC_SUCCESS;
  }
  /// Whether every particle is at the end of its step: only then may the loop reorganise the
  /// particles, take the totals or write a restartable checkpoint (block time steps).
  virtual bool synchronised() const { return true; }
  /// A method that owns its steps: the state predicted to t within the step it takes next.
  virtual PetscErrorCode predict(double t, Vec P) {
    (void)t, (void)P;
    return PETSC_ERR_SUP;
  }
};

/// A PETSc TS. The TS is recreated whenever the particles are reorganised (adopt); the counters of
/// the ones retired are carried into the summary.
class TsStepper final : public Stepper {
public:
  ~TsStepper() override;
  /// Takes ownership of ts, retiring (and destroying) the previous one.
  PetscErrorCode adopt(TS ts);
  std::string describe() const override;
  PetscErrorCode adaptive(bool *adaptive) const override;
  bool follows_proposal() const override { return true; }
  PetscErrorCode advance(const StepRequest &req, StepResult *res) override;
  bool changes_restart() const override { return false; }
  PetscErrorCode state_changed(double) override { return PETSC_SUCCESS; } // the TS reads U each step
  PetscErrorCode set_time(double t) override { return TSSetTime(ts_, t); }
  PetscErrorCode monitor() override;
  PetscErrorCode view() override { return TSViewFromOptions(ts_, nullptr, "-ts_view"); }
  PetscErrorCode summary(Json &integrator, Json &method) const override;
  TS ts() const override { return ts_; }
  PetscErrorCode own_step(double target, bool *owns, double *dt, bool *lands) override;
  bool synchronised() const override;
  PetscErrorCode predict(double t, Vec P) override;

private:
  bool block() const;
  TS ts_ = nullptr;
  long long rejected_ = 0, nonlinear_ = 0, linear_ = 0; // counters of retired TS objects
};

} // namespace sph
