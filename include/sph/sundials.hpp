#pragma once
// SUNDIALS integrators behind the run loop's stepping interface (DESIGN §7): ARKODE ERKStep
// (explicit tables, adaptive or fixed steps), ARKStep implicit (DIRK) or IMEX with the nonlinear
// systems solved by a PETSc SNES (SUNNonlinSol_PetscSNES, options prefix arkode_), and CVODE
// (BDF or Adams, SNES with prefix cvode_). Vectors are the run's PETSc Vec wrapped by
// N_VMake_Petsc. The memory is recreated whenever the local size changes (migration, sort),
// carrying t and the last step size; a state changed between steps (wrapped coordinates, switch
// updates) resets the method at the current time.
#include <petscsnes.h>

#include <string>

#include "sph/config.hpp"
#include "sph/stepper.hpp"

struct _generic_N_Vector;             // SUNDIALS N_Vector
struct _generic_SUNNonlinearSolver;   // SUNDIALS SUNNonlinearSolver

namespace sph {

/// Counters of a SUNDIALS run, summed over every recreation of the integrator memory.
struct StepperStats {
  long long steps = 0, attempts = 0, error_failures = 0, rhs_explicit = 0, rhs_implicit = 0;
  long long nonlinear_iterations = 0, linear_iterations = 0, nonlinear_failures = 0, resets = 0, recreations = 0;
};

class SundialsStepper final : public Stepper {
public:
  /// part: 0 the whole right-hand side, 1 its explicit part, 2 its implicit part (IMEX).
  using Rhs = PetscErrorCode (*)(void *ctx, double t, Vec U, Vec F, int part);
  SundialsStepper(MPI_Comm comm, const Config &cfg, Rhs rhs, void *ctx) : comm_(comm), cfg_(cfg), rhs_(rhs), ctx_(ctx) {}
  ~SundialsStepper() override;
  /// (Re)creates the integrator for the state U (whose size may have changed) at time t.
  /// atol: the absolute tolerance per state entry (shaped as U; the caller keeps it).
  PetscErrorCode setup(Vec U, double t, double h_initial, Vec atol);
  /// Takes one step of at most h_max without passing t_stop (fixed: exactly min(h_max, t_stop - t)).
  /// On return *t_new is the time reached; a step the method could not take (its error or
  /// nonlinear convergence test, not the right-hand side) leaves *failure non-empty, saying why.
  PetscErrorCode step(double h_max, double t_stop, bool fixed, double *t_new, std::string *failure);
  /// The state vector was changed outside the integrator at time t: restart the method there.
  PetscErrorCode reset(double t);
  /// Whether the method controls its error (all but ARKODE with fixed steps).
  bool error_controlled() const { return !(cfg_.integrator == IntegratorKind::Arkode && cfg_.arkode_fixed_step); }
  /// Step size the method would try next (adaptive methods).
  double next_step() const { return h_next_; }
  const StepperStats &stats() const { return stats_; }
  void destroy();

  // The run loop's Stepper: one step of at most the explicit bound, not passing the target.
  std::string describe() const override;
  PetscErrorCode adaptive(bool *adaptive) const override;
  bool follows_proposal() const override { return false; }
  PetscErrorCode advance(const StepRequest &req, StepResult *res) override;
  bool changes_restart() const override { return true; }
  PetscErrorCode state_changed(double t) override { return reset(t); }
  PetscErrorCode set_time(double) override { return PETSC_SUCCESS; } // setup() takes the time
  PetscErrorCode monitor() override { return PETSC_SUCCESS; }
  PetscErrorCode view() override { return PETSC_SUCCESS; }
  PetscErrorCode summary(Json &integrator, Json &method) const override;

private:
  static int rhs_full(double t, ::_generic_N_Vector *y, ::_generic_N_Vector *f, void *ctx);
  static int rhs_explicit(double t, ::_generic_N_Vector *y, ::_generic_N_Vector *f, void *ctx);
  static int rhs_implicit(double t, ::_generic_N_Vector *y, ::_generic_N_Vector *f, void *ctx);
  static PetscErrorCode snes_monitor(SNES, PetscInt it, PetscReal, void *ctx);
  static PetscErrorCode ksp_monitor(KSP, PetscInt it, PetscReal, void *ctx);
  static PetscErrorCode snes_converged(SNES, PetscInt it, PetscReal xnorm, PetscReal snorm, PetscReal fnorm,
                                       SNESConvergedReason *reason, void *ctx);
  int call(double t, ::_generic_N_Vector *y, ::_generic_N_Vector *f, int part);
  void harvest(); // adds the current memory's counters to stats_
  PetscErrorCode make_snes(const char *prefix);

  MPI_Comm comm_;
  const Config &cfg_;
  Rhs rhs_;
  void *ctx_;
  void *sunctx_ = nullptr; // SUNContext
  void *mem_ = nullptr;    // ERKStep / ARKStep / CVODE memory
  ::_generic_N_Vector *y_ = nullptr;
  ::_generic_SUNNonlinearSolver *nls_ = nullptr;
  SNES snes_ = nullptr;
  Mat J_ = nullptr;
  Vec U_ = nullptr;
  ::_generic_N_Vector *ewt_ = nullptr; // the integrator's error weights (its convergence test)
  Vec scratch_ = nullptr;
  double t_ = 0, h_next_ = 0;
  int kind_ = 0; // 0 ERKStep, 1 ARKStep, 2 CVODE
  PetscErrorCode rhs_error_ = PETSC_SUCCESS;
  StepperStats stats_;
  long long nl_iters_ = 0, lin_iters_ = 0;
  long seen_[6] = {0, 0, 0, 0, 0, 0}; // counters of the current memory already added to stats_
};

} // namespace sph
