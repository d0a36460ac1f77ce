// The run loop's stepper for a PETSc TS: one TSStep per loop step, then TSMonitor, as TSSolve does.
#include "sph/stepper.hpp"

#include "sph/kdk_block.hpp"

#include <cstdio>

namespace sph {

namespace {
/// The step rejections, nonlinear and linear iterations of a TS so far.
PetscErrorCode ts_counters(TS ts, long long *rejected, long long *nonlinear, long long *linear) {
  PetscFunctionBeginUser;
  PetscInt rej = 0, nl = 0, lin = 0;
  PetscCall(TSGetStepRejections(ts, &rej));
  PetscCall(TSGetSNESIterations(ts, &nl));
  PetscCall(TSGetKSPIterations(ts, &lin));
  *rejected = rej, *nonlinear = nl, *linear = lin;
  PetscFunctionReturn(PETSC_SUCCESS);
}
} // namespace

TsStepper::~TsStepper() {
  if (ts_) TSDestroy(&ts_);
}

PetscErrorCode TsStepper::adopt(TS ts) {
  PetscFunctionBeginUser;
  if (ts_) {
    long long rej = 0, nl = 0, lin = 0;
    PetscCall(ts_counters(ts_, &rej, &nl, &lin));
    rejected_ += rej, nonlinear_ += nl, linear_ += lin;
    PetscCall(TSDestroy(&ts_));
  }
  ts_ = ts;
  PetscFunctionReturn(PETSC_SUCCESS);
}

std::string TsStepper::describe() const {
  TSType tt = nullptr;
  if (TSGetType(ts_, &tt) != PETSC_SUCCESS || !tt) return "TS";
  return std::string("TS ") + tt;
}

PetscErrorCode TsStepper::adaptive(bool *adaptive) const {
  PetscFunctionBeginUser;
  TSAdapt adapt;
  PetscCall(TSGetAdapt(ts_, &adapt));
  PetscBool none;
  PetscCall(PetscObjectTypeCompare((PetscObject)adapt, TSADAPTNONE, &none));
  *adaptive = !none;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// One TSStep of req.dt; an adaptive TS's next proposal comes back, and its step is checked unless
/// it was cut to land on an output time.
PetscErrorCode TsStepper::advance(const StepRequest &req, StepResult *res) {
  PetscFunctionBeginUser;
  PetscCall(TSSetTimeStep(ts_, req.dt));
  PetscCall(TSStep(ts_));
  TSConvergedReason reason;
  PetscCall(TSGetConvergedReason(ts_, &reason));
  if (reason < 0) {
    char why[160];
    std::snprintf(why, sizeof why, "the time step failed at t = %g (TS reason %s)", req.t,
                  TSConvergedReasons[reason]);
    res->failure = why;
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscReal tnow;
  PetscCall(TSGetTime(ts_, &tnow));
  res->t = tnow;
  PetscCall(monitor()); // -ts_monitor and the other TS monitors, as TSSolve calls them
  if (req.adaptive) {
    PetscReal next;
    PetscCall(TSGetTimeStep(ts_, &next));
    res->next_dt = next;
    res->shortened = !req.landing;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

bool TsStepper::block() const {
  PetscBool is = PETSC_FALSE;
  return ts_ && PetscObjectTypeCompare((PetscObject)ts_, TSKDKBLOCK, &is) == PETSC_SUCCESS && is;
}

PetscErrorCode TsStepper::own_step(double target, bool *owns, double *dt, bool *lands) {
  PetscFunctionBeginUser;
  *owns = block();
  if (!*owns) PetscFunctionReturn(PETSC_SUCCESS);
  PetscReal step;
  PetscBool l;
  PetscCall(TSKDKBlockNextStep(ts_, target, &step, &l));
  *dt = step, *lands = l;
  PetscFunctionReturn(PETSC_SUCCESS);
}

bool TsStepper::synchronised() const {
  PetscBool sync = PETSC_TRUE;
  if (block() && TSKDKBlockSynchronised(ts_, &sync) != PETSC_SUCCESS) return false;
  return sync;
}

PetscErrorCode TsStepper::predict(double t, Vec P) {
  PetscFunctionBeginUser;
  PetscCall(TSKDKBlockPredict(ts_, t, P));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode TsStepper::monitor() {
  PetscFunctionBeginUser;
  PetscInt steps;
  PetscReal t;
  Vec u;
  PetscCall(TSGetStepNumber(ts_, &steps));
  PetscCall(TSGetTime(ts_, &t));
  PetscCall(TSGetSolution(ts_, &u));
  PetscCall(TSMonitor(ts_, steps, t, u));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// The TS type, its rejections and nonlinear and linear iterations (over every TS of the run), its
/// adaptor and tolerances.
PetscErrorCode TsStepper::summary(Json &it, Json &m) const {
  PetscFunctionBeginUser;
  TSType tt;
  PetscCall(TSGetType(ts_, &tt));
  m.set("ts_type", tt);
  it.set("ts_type", tt);
  long long rej = 0, nl = 0, lin = 0;
  PetscCall(ts_counters(ts_, &rej, &nl, &lin));
  it.set("rejected_steps", rej + rejected_);
  it.set("nonlinear_iterations", nl + nonlinear_);
  it.set("linear_iterations", lin + linear_);
  TSAdapt adapt;
  PetscCall(TSGetAdapt(ts_, &adapt));
  TSAdaptType at;
  PetscCall(TSAdaptGetType(adapt, &at));
  it.set("adapt", at);
  PetscReal rt, atol;
  PetscCall(TSGetTolerances(ts_, &atol, nullptr, &rt, nullptr));
  it.set("rtol", rt);
  it.set("atol", atol);
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace sph
