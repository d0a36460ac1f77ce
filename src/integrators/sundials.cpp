#include "sph/sundials.hpp"

#include "sph/options_check.hpp"

#include <arkode/arkode_arkstep.h>
#include <arkode/arkode_erkstep.h>
#include <cvode/cvode.h>
#include <nvector/nvector_petsc.h>
#include <sundials/sundials_context.h>
#include <sunnonlinsol/sunnonlinsol_petscsnes.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace sph {

namespace {

// SUNDIALS reports through our error (one line, via PETSc); its own printing is silenced.
void quiet_handler(int, const char *, const char *, char *, void *) {}

const char *kDefaultErk = "ARKODE_DORMAND_PRINCE_7_4_5";
const char *kDefaultDirk = "ARKODE_SDIRK_5_3_4";
const char *kImexErk = "ARKODE_ARK436L2SA_ERK_6_3_4";
const char *kImexDirk = "ARKODE_ARK436L2SA_DIRK_6_3_4";

} // namespace

int SundialsStepper::call(double t, N_Vector y, N_Vector f, int part) {
  if (rhs_error_) return -1;
  Vec Y = N_VGetVector_Petsc(y), F = N_VGetVector_Petsc(f);
  const PetscErrorCode ierr = rhs_(ctx_, t, Y, F, part);
  if (ierr) {
    rhs_error_ = ierr;
    return -1; // unrecoverable: the run stops with the evaluation's own error
  }
  return 0;
}
int SundialsStepper::rhs_full(double t, N_Vector y, N_Vector f, void *ctx) {
  return static_cast<SundialsStepper *>(ctx)->call(t, y, f, 0);
}
int SundialsStepper::rhs_explicit(double t, N_Vector y, N_Vector f, void *ctx) {
  return static_cast<SundialsStepper *>(ctx)->call(t, y, f, 1);
}
int SundialsStepper::rhs_implicit(double t, N_Vector y, N_Vector f, void *ctx) {
  return static_cast<SundialsStepper *>(ctx)->call(t, y, f, 2);
}

PetscErrorCode SundialsStepper::snes_monitor(SNES, PetscInt it, PetscReal, void *ctx) {
  if (it > 0) ++static_cast<SundialsStepper *>(ctx)->nl_iters_;
  return PETSC_SUCCESS;
}
PetscErrorCode SundialsStepper::ksp_monitor(KSP, PetscInt it, PetscReal, void *ctx) {
  if (it > 0) ++static_cast<SundialsStepper *>(ctx)->lin_iters_;
  return PETSC_SUCCESS;
}

// The integrator's own nonlinear convergence test on top of PETSc's (SUNNonlinSol_PetscSNES leaves
// convergence to the SNES): the Newton correction is small enough once its weighted RMS norm with
// the integrator's error weights 1 / (rtol |y| + atol) is at most 0.1, the tolerance factor CVODE
// and ARKODE apply to their own Newton iterations. PETSc's default test alone asks for a residual
// reduction of 1e-8, which a right-hand side with a noise floor (H converged to a tolerance) cannot
// give: every step then failed its solve and the step size collapsed.
PetscErrorCode SundialsStepper::snes_converged(SNES snes, PetscInt it, PetscReal xnorm, PetscReal snorm,
                                               PetscReal fnorm, SNESConvergedReason *reason, void *ctx) {
  PetscFunctionBeginUser;
  auto *self = static_cast<SundialsStepper *>(ctx);
  PetscCall(SNESConvergedDefault(snes, it, xnorm, snorm, fnorm, reason, nullptr));
  if (*reason != SNES_CONVERGED_ITERATING || it == 0 || !self->ewt_) PetscFunctionReturn(PETSC_SUCCESS);
  const int flag = self->kind_ == 1 ? ARKStepGetErrWeights(self->mem_, self->ewt_)
                                    : CVodeGetErrWeights(self->mem_, self->ewt_);
  if (flag < 0) PetscFunctionReturn(PETSC_SUCCESS);
  Vec dx;
  PetscCall(SNESGetSolutionUpdate(snes, &dx));
  PetscCall(VecPointwiseMult(self->scratch_, dx, N_VGetVector_Petsc(self->ewt_)));
  PetscReal norm;
  PetscInt n;
  PetscCall(VecNorm(self->scratch_, NORM_2, &norm));
  PetscCall(VecGetSize(self->scratch_, &n));
  if (n > 0 && norm / std::sqrt(static_cast<double>(n)) <= 0.1) *reason = SNES_CONVERGED_SNORM_RELATIVE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode SundialsStepper::make_snes(const char *prefix) {
  PetscFunctionBeginUser;
  SUNContext sctx = static_cast<SUNContext>(sunctx_);
  PetscCall(SNESCreate(comm_, &snes_));
  PetscCall(SNESSetOptionsPrefix(snes_, prefix));
  nls_ = SUNNonlinSol_PetscSNES(y_, snes_, sctx); // sets the SNES function itself
  PetscCheck(nls_, comm_, PETSC_ERR_LIB, "SUNNonlinSol_PetscSNES failed");
  // Matrix-free Newton-Krylov: finite-difference Jacobian products of the SUNDIALS nonlinear
  // system, no preconditioner unless the options ask for one (DESIGN §12: after the NLS).
  PetscCall(MatCreateSNESMF(snes_, &J_));
  PetscCall(MatMFFDSetOptionsPrefix(J_, prefix));
  PetscCall(MatSetFromOptions(J_)); // -<prefix>mat_mffd_err, -<prefix>mat_mffd_type, ...
  PetscCall(SNESSetJacobian(snes_, J_, J_, MatMFFDComputeJacobian, nullptr));
  KSP ksp;
  PC pc;
  PetscCall(SNESGetKSP(snes_, &ksp));
  PetscCall(KSPSetType(ksp, KSPGMRES));
  PetscCall(KSPGetPC(ksp, &pc));
  PetscCall(PCSetType(pc, PCNONE));
  PetscCall(SNESMonitorSet(snes_, snes_monitor, this, nullptr));
  PetscCall(KSPMonitorSet(ksp, ksp_monitor, this, nullptr));
  ewt_ = N_VClone(y_);
  PetscCheck(ewt_, comm_, PETSC_ERR_LIB, "N_VClone failed");
  PetscCall(VecDuplicate(U_, &scratch_));
  PetscCall(SNESSetConvergenceTest(snes_, snes_converged, this, nullptr));
  PetscCall(SNESSetFromOptions(snes_));
  note_options_read(prefix, {"snes_", "ksp_", "pc_", "mat_"});
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode SundialsStepper::setup(Vec U, double t, double h_initial, Vec atol) {
  PetscFunctionBeginUser;
  if (mem_) {
    harvest();
    ++stats_.recreations;
  }
  destroy();
  if (!sunctx_) {
    SUNContext sctx = nullptr;
    PetscCheck(SUNContext_Create(static_cast<void *>(&comm_), &sctx) == 0, comm_, PETSC_ERR_LIB,
               "SUNContext_Create failed");
    sunctx_ = sctx;
  }
  SUNContext sctx = static_cast<SUNContext>(sunctx_);
  U_ = U, t_ = t;
  y_ = N_VMake_Petsc(U, sctx);
  PetscCheck(y_, comm_, PETSC_ERR_LIB, "N_VMake_Petsc failed");
  int flag = 0;
  // The absolute tolerance per entry (the *SVtolerances calls copy it into the integrator's memory).
  N_Vector abstol = N_VMake_Petsc(atol, sctx);
  PetscCheck(abstol, comm_, PETSC_ERR_LIB, "N_VMake_Petsc failed");
  auto ok = [&](int f, const char *what) -> PetscErrorCode {
    PetscFunctionBeginUser;
    PetscCheck(f >= 0, comm_, PETSC_ERR_LIB, "SUNDIALS: %s failed (flag %d)", what, f);
    PetscFunctionReturn(PETSC_SUCCESS);
  };
  if (cfg_.integrator == IntegratorKind::Arkode && cfg_.arkode_method == "erk") {
    kind_ = 0;
    mem_ = ERKStepCreate(rhs_full, t, y_, sctx);
    PetscCheck(mem_, comm_, PETSC_ERR_LIB, "ERKStepCreate failed");
    const std::string tab = cfg_.arkode_erk_table.empty() ? kDefaultErk : cfg_.arkode_erk_table;
    PetscCall(ok(ERKStepSetTableName(mem_, tab.c_str()), "-arkode_erk_table"));
    PetscCall(ok(ERKStepSetUserData(mem_, this), "ERKStepSetUserData"));
    PetscCall(ok(ERKStepSetErrHandlerFn(mem_, quiet_handler, nullptr), "ERKStepSetErrHandlerFn"));
    PetscCall(ok(ERKStepSVtolerances(mem_, cfg_.arkode_rtol, abstol), "-arkode_rtol/-arkode_atol"));
    PetscCall(ok(ERKStepSetMaxNumSteps(mem_, -1), "ERKStepSetMaxNumSteps"));
    if (h_initial > 0) PetscCall(ok(ERKStepSetInitStep(mem_, h_initial), "ERKStepSetInitStep"));
  } else if (cfg_.integrator == IntegratorKind::Arkode) {
    kind_ = 1;
    const bool imex = cfg_.arkode_method == "imex";
    mem_ = imex ? ARKStepCreate(rhs_explicit, rhs_implicit, t, y_, sctx) : ARKStepCreate(nullptr, rhs_full, t, y_, sctx);
    PetscCheck(mem_, comm_, PETSC_ERR_LIB, "ARKStepCreate failed");
    const std::string it = !cfg_.arkode_dirk_table.empty() ? cfg_.arkode_dirk_table : imex ? kImexDirk : kDefaultDirk;
    const std::string et = !imex ? "ARKODE_ERK_NONE" : !cfg_.arkode_erk_table.empty() ? cfg_.arkode_erk_table : kImexErk;
    flag = ARKStepSetTableName(mem_, it.c_str(), et.c_str());
    PetscCheck(flag >= 0, comm_, PETSC_ERR_USER,
               "-arkode_dirk_table %s / -arkode_erk_table %s: not a valid %s table choice (flag %d)", it.c_str(),
               et.c_str(), imex ? "IMEX (matching ARK pair)" : "implicit", flag);
    PetscCall(ok(ARKStepSetUserData(mem_, this), "ARKStepSetUserData"));
    PetscCall(ok(ARKStepSetErrHandlerFn(mem_, quiet_handler, nullptr), "ARKStepSetErrHandlerFn"));
    PetscCall(ok(ARKStepSVtolerances(mem_, cfg_.arkode_rtol, abstol), "-arkode_rtol/-arkode_atol"));
    PetscCall(ok(ARKStepSetMaxNumSteps(mem_, -1), "ARKStepSetMaxNumSteps"));
    if (h_initial > 0) PetscCall(ok(ARKStepSetInitStep(mem_, h_initial), "ARKStepSetInitStep"));
    PetscCall(make_snes("arkode_"));
    PetscCall(ok(ARKStepSetNonlinearSolver(mem_, nls_), "ARKStepSetNonlinearSolver"));
  } else {
    kind_ = 2;
    mem_ = CVodeCreate(cfg_.cvode_method == "bdf" ? CV_BDF : CV_ADAMS, sctx);
    PetscCheck(mem_, comm_, PETSC_ERR_LIB, "CVodeCreate failed");
    PetscCall(ok(CVodeInit(mem_, rhs_full, t, y_), "CVodeInit"));
    PetscCall(ok(CVodeSetUserData(mem_, this), "CVodeSetUserData"));
    PetscCall(ok(CVodeSetErrHandlerFn(mem_, quiet_handler, nullptr), "CVodeSetErrHandlerFn"));
    PetscCall(ok(CVodeSVtolerances(mem_, cfg_.cvode_rtol, abstol), "-cvode_rtol/-cvode_atol"));
    PetscCall(ok(CVodeSetMaxNumSteps(mem_, -1), "CVodeSetMaxNumSteps"));
    if (cfg_.cvode_max_order > 0) PetscCall(ok(CVodeSetMaxOrd(mem_, cfg_.cvode_max_order), "-cvode_max_order"));
    if (h_initial > 0) PetscCall(ok(CVodeSetInitStep(mem_, h_initial), "CVodeSetInitStep"));
    PetscCall(make_snes("cvode_"));
    PetscCall(ok(CVodeSetNonlinearSolver(mem_, nls_), "CVodeSetNonlinearSolver"));
  }
  N_VDestroy(abstol);
  h_next_ = h_initial;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode SundialsStepper::step(double h_max, double t_stop, bool fixed, double *t_new,
                                     std::string *failure) {
  PetscFunctionBeginUser;
  PetscCheck(mem_, comm_, PETSC_ERR_ORDER, "SundialsStepper::step before setup");
  const double h = std::min(h_max, t_stop - t_);
  double tret = t_;
  int flag = 0;
  const char *name = "";
  rhs_error_ = PETSC_SUCCESS;
  if (kind_ == 0) {
    ERKStepSetStopTime(mem_, t_stop);
    if (fixed) ERKStepSetFixedStep(mem_, h);
    else ERKStepSetMaxStep(mem_, h_max);
    flag = ERKStepEvolve(mem_, t_stop, y_, &tret, ARK_ONE_STEP);
    if (flag < 0) name = ERKStepGetReturnFlagName(flag);
    ERKStepGetCurrentStep(mem_, &h_next_);
  } else if (kind_ == 1) {
    ARKStepSetStopTime(mem_, t_stop);
    if (fixed) ARKStepSetFixedStep(mem_, h);
    else ARKStepSetMaxStep(mem_, h_max);
    flag = ARKStepEvolve(mem_, t_stop, y_, &tret, ARK_ONE_STEP);
    if (flag < 0) name = ARKStepGetReturnFlagName(flag);
    ARKStepGetCurrentStep(mem_, &h_next_);
  } else {
    CVodeSetStopTime(mem_, t_stop);
    CVodeSetMaxStep(mem_, h_max);
    flag = CVode(mem_, t_stop, y_, &tret, CV_ONE_STEP);
    if (flag < 0) name = CVodeGetReturnFlagName(flag);
    CVodeGetCurrentStep(mem_, &h_next_);
  }
  failure->clear();
  if (flag < 0) {
    PetscCall(rhs_error_); // the right-hand side failed: its own error says why
    char msg[256];
    std::snprintf(msg, sizeof msg, "%s step failed at t = %g (%s)", describe().c_str(), t_, name);
    *failure = msg;
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  t_ = tret;
  *t_new = tret;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode SundialsStepper::reset(double t) {
  PetscFunctionBeginUser;
  harvest();
  ++stats_.resets;
  t_ = t;
  int flag = 0;
  if (kind_ == 0) {
    flag = ERKStepReset(mem_, t, y_);
    if (h_next_ > 0) ERKStepSetInitStep(mem_, h_next_);
  } else if (kind_ == 1) {
    flag = ARKStepReset(mem_, t, y_);
    if (h_next_ > 0) ARKStepSetInitStep(mem_, h_next_);
  } else {
    flag = CVodeReInit(mem_, t, y_);
    if (h_next_ > 0) CVodeSetInitStep(mem_, h_next_);
  }
  PetscCheck(flag >= 0, comm_, PETSC_ERR_LIB, "SUNDIALS reset failed (flag %d)", flag);
  PetscFunctionReturn(PETSC_SUCCESS);
}

SundialsStepper::~SundialsStepper() {
  destroy();
  if (sunctx_) {
    SUNContext sctx = static_cast<SUNContext>(sunctx_);
    SUNContext_Free(&sctx);
    sunctx_ = nullptr;
  }
}

void SundialsStepper::harvest() {
  if (!mem_) return;
  struct {
    long nst = 0, natt = 0, netf = 0, nfe = 0, nfi = 0, nncf = 0;
  } c;
  if (kind_ == 0) {
    ERKStepGetNumSteps(mem_, &c.nst);
    ERKStepGetNumStepAttempts(mem_, &c.natt);
    ERKStepGetNumErrTestFails(mem_, &c.netf);
    ERKStepGetNumRhsEvals(mem_, &c.nfe);
  } else if (kind_ == 1) {
    ARKStepGetNumSteps(mem_, &c.nst);
    ARKStepGetNumStepAttempts(mem_, &c.natt);
    ARKStepGetNumErrTestFails(mem_, &c.netf);
    ARKStepGetNumRhsEvals(mem_, &c.nfe, &c.nfi);
    ARKStepGetNumStepSolveFails(mem_, &c.nncf);
  } else {
    CVodeGetNumSteps(mem_, &c.nst);
    c.natt = c.nst;
    CVodeGetNumErrTestFails(mem_, &c.netf);
    CVodeGetNumRhsEvals(mem_, &c.nfe);
    CVodeGetNumNonlinSolvConvFails(mem_, &c.nncf);
    c.natt += c.netf + c.nncf;
  }
  // Counters may or may not survive a reset: count what is new since the last look.
  auto delta = [](long now, long &seen) {
    const long d = now >= seen ? now - seen : now;
    seen = now;
    return d;
  };
  stats_.steps += delta(c.nst, seen_[0]);
  stats_.attempts += delta(c.natt, seen_[1]);
  stats_.error_failures += delta(c.netf, seen_[2]);
  stats_.rhs_explicit += delta(c.nfe, seen_[3]);
  stats_.rhs_implicit += delta(c.nfi, seen_[4]);
  stats_.nonlinear_failures += delta(c.nncf, seen_[5]);
  stats_.nonlinear_iterations += nl_iters_, nl_iters_ = 0;
  stats_.linear_iterations += lin_iters_, lin_iters_ = 0;
}

std::string SundialsStepper::describe() const {
  if (cfg_.integrator == IntegratorKind::Cvode)
    return std::string("CVODE ") + (cfg_.cvode_method == "bdf" ? "BDF" : "Adams") + " + SNES (cvode_)";
  if (cfg_.arkode_method == "erk")
    return std::string("ARKODE ERKStep ") + (cfg_.arkode_erk_table.empty() ? kDefaultErk : cfg_.arkode_erk_table) +
           (cfg_.arkode_fixed_step ? " (fixed steps)" : "");
  if (cfg_.arkode_method == "dirk")
    return std::string("ARKODE ARKStep implicit ") +
           (cfg_.arkode_dirk_table.empty() ? kDefaultDirk : cfg_.arkode_dirk_table) + " + SNES (arkode_)";
  return std::string("ARKODE ARKStep IMEX ") + (cfg_.arkode_dirk_table.empty() ? kImexDirk : cfg_.arkode_dirk_table) +
         " / " + (cfg_.arkode_erk_table.empty() ? kImexErk : cfg_.arkode_erk_table) + " + SNES (arkode_)";
}

PetscErrorCode SundialsStepper::adaptive(bool *adaptive) const {
  PetscFunctionBeginUser;
  *adaptive = error_controlled() && !(cfg_.ts_fixed_dt > 0);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// One step of at most the bound that does not pass the target; a step shorter than the bound that is
/// not the landing on the target was cut by the error control and is checked.
PetscErrorCode SundialsStepper::advance(const StepRequest &req, StepResult *res) {
  PetscFunctionBeginUser;
  double tnew;
  PetscCall(step(req.bound, req.target, !req.adaptive, &tnew, &res->failure));
  if (!res->failure.empty()) PetscFunctionReturn(PETSC_SUCCESS);
  res->t = tnew;
  const double dt = tnew - req.t;
  res->shortened = req.adaptive && dt < req.bound * (1 - 1e-9) &&
                   !(req.landing && std::fabs(tnew - req.target) <= req.eps);
  res->reason_adapt = true;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// The method, its internal steps and attempts, error-test failures, evaluations of each part,
/// nonlinear and linear iterations, resets and recreations, and its tolerances.
PetscErrorCode SundialsStepper::summary(Json &it, Json &m) const {
  PetscFunctionBeginUser;
  const StepperStats &st = stats_;
  it.set("method", describe());
  m.set("sundials", describe());
  bool a;
  PetscCall(adaptive(&a));
  it.set("adaptive", a);
  it.set("internal_steps", st.steps);
  it.set("step_attempts", st.attempts);
  it.set("rejected_steps", st.attempts - st.steps);
  it.set("error_test_failures", st.error_failures);
  it.set("rhs_explicit", st.rhs_explicit);
  it.set("rhs_implicit", st.rhs_implicit);
  it.set("nonlinear_iterations", st.nonlinear_iterations);
  it.set("linear_iterations", st.linear_iterations);
  it.set("nonlinear_failures", st.nonlinear_failures);
  it.set("resets", st.resets);
  it.set("recreations", st.recreations);
  const bool ark = cfg_.integrator == IntegratorKind::Arkode;
  it.set("rtol", ark ? cfg_.arkode_rtol : cfg_.cvode_rtol);
  it.set("atol", ark ? cfg_.arkode_atol : cfg_.cvode_atol);
  PetscFunctionReturn(PETSC_SUCCESS);
}

void SundialsStepper::destroy() {
  if (mem_) {
    if (kind_ == 0) ERKStepFree(&mem_);
    else if (kind_ == 1) ARKStepFree(&mem_);
    else CVodeFree(&mem_);
    mem_ = nullptr;
    for (long &v : seen_) v = 0;
  }
  if (nls_) SUNNonlinSolFree(nls_), nls_ = nullptr;
  if (J_) MatDestroy(&J_);
  if (snes_) SNESDestroy(&snes_);
  if (ewt_) N_VDestroy(ewt_), ewt_ = nullptr;
  if (scratch_) VecDestroy(&scratch_);
  if (y_) N_VDestroy(y_), y_ = nullptr; // leaves the PETSc Vec alive
}

} // namespace sph
