// The integrators: PETSc TS (kdk and PETSc's types) and SUNDIALS, and their tolerances.
#include "run/simulation_impl.hpp"

namespace sph {
namespace run_detail {

template <int D> PetscErrorCode Simulation<D>::create_integrator() {
  PetscFunctionBeginUser;
  if (cfg_.integrator == IntegratorKind::TS) {
    if (!r_.tss) {
      auto s = std::make_unique<TsStepper>();
      r_.tss = s.get();
      r_.stepper = std::move(s);
    }
    PetscCall(create_ts());
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  r_.ii_in_rhs = true;
  PetscCheck(!(cfg_.ii && cfg_.ii_level == 1), comm_, PETSC_ERR_USER,
             "-ii_level 1 (implicit positions in the drift) needs -integrator ts -ts_type kdk");
  if (!r_.sun) {
    auto s = std::make_unique<SundialsStepper>(comm_, cfg_, sundials_callback, this);
    r_.sun = s.get();
    r_.stepper = std::move(s);
  }
  double h0 = r_.sun->next_step() > 0 ? r_.sun->next_step() : r_.dt;
  if (!(h0 > 0)) { // first creation: start from the explicit bounds
    const HydroStats &hs = r_.hydro.stats();
    h0 = std::min({hs.dt_cfl, hs.dt_energy, hs.dt_force, r_.dt_body});
    if (cfg_.ts_fixed_dt > 0) h0 = cfg_.ts_fixed_dt;
  }
  Vec atol; // -arkode_atol / -cvode_atol per state entry, in the run's scales
  PetscCall(tolerance_vector(cfg_.integrator == IntegratorKind::Arkode ? cfg_.arkode_atol : cfg_.cvode_atol,
                             &atol));
  PetscCall(r_.sun->setup(r_.U, r_.t, h0, atol));
  PetscCall(VecDestroy(&atol));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode Simulation<D>::measure_tolerance_scales() {
  PetscFunctionBeginUser;
  double loc[4] = {0, 0, 0, 0}, all[4];
  PetscCall(r_.with_view([&](const ParticleView &p) {
    PetscFunctionBeginUser;
    for (int i = 0; i < p.n; ++i) {
      double v2 = 0;
      for (int a = 0; a < D; ++a) v2 += p.v[D * i + a] * p.v[D * i + a];
      loc[0] += p.H[i], loc[1] += p.m[i] * v2, loc[2] += p.m[i] * p.u[i], loc[3] += p.m[i];
    }
    PetscFunctionReturn(PETSC_SUCCESS);
  }));
  PetscCallMPI(MPI_Allreduce(loc, all, 4, MPI_DOUBLE, MPI_SUM, comm_));
  const double g = cfg_.gamma, speed2 = (all[1] + g * (g - 1) * all[2]) / all[3];
  r_.tol_scale[0] = all[0] / static_cast<double>(r_.n_total);
  r_.tol_scale[1] = std::sqrt(speed2);
  r_.tol_scale[2] = speed2;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// A vector shaped as the state with atol times each block's scale (positions, velocities, energies;
/// 1 for the switches' dimensionless blocks). A scale that is not positive (a state at rest and without
/// internal energy, or a restart from an older snapshot) falls back to 1, the unscaled tolerance.
template <int D> PetscErrorCode Simulation<D>::tolerance_vector(double atol, Vec *out) const {
  PetscFunctionBeginUser;
  PetscCall(VecDuplicate(r_.U, out));
  PetscCall(VecSet(*out, atol));
  double *a;
  PetscCall(VecGetArray(*out, &a));
  auto scale = [&](int k) { return r_.tol_scale[k] > 0 && std::isfinite(r_.tol_scale[k]) ? r_.tol_scale[k] : 1.0; };
  for (int i = 0; i < D * r_.n; ++i) a[i] *= scale(0), a[D * r_.n + i] *= scale(1);
  for (int i = 0; i < r_.n; ++i) a[2 * D * r_.n + i] *= scale(2);
  PetscCall(VecRestoreArray(*out, &a));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode Simulation<D>::create_ts() {
  PetscFunctionBeginUser;
  TS ts;
  PetscCall(TSCreate(comm_, &ts));
  PetscCall(r_.tss->adopt(ts)); // retires the TS of the previous layout, keeping its counters
  PetscCall(TSSetProblemType(ts, TS_NONLINEAR));
  PetscCall(TSSetType(ts, TSKDK));
  PetscCall(TSSetRHSFunction(ts, nullptr, rhs_callback, this));
  PetscCall(TSSetTime(ts, r_.t));
  PetscCall(TSSetStepNumber(ts, static_cast<PetscInt>(r_.step)));
  PetscCall(TSSetTimeStep(ts, r_.dt > 0 ? r_.dt : 1e-6));
  PetscCall(TSSetMaxTime(ts, r_.t_end));
  PetscCall(TSSetMaxSteps(ts, PETSC_MAX_INT));
  PetscCall(TSSetExactFinalTime(ts, TS_EXACTFINALTIME_MATCHSTEP));
  TSAdapt adapt;
  PetscCall(TSGetAdapt(ts, &adapt));
  PetscCall(TSAdaptSetType(adapt, TSADAPTNONE)); // the CFL sets the step unless -ts_adapt_type asks otherwise
  PetscCall(TSSetSolution(ts, r_.U));
  PetscCall(TSSetFromOptions(ts));
  note_options_read("", {"ts_"});
  PetscCall(TSSetMaxTime(ts, r_.t_end));
  {
    // The TS types that integrate dU/dt = F(t, U) here. PETSc's others need what a plain right-hand
    // side does not give (alpha2: a second-order form; basicsymplectic, mprk: split systems; discgrad: a
    // gradient; irk: an assembled Jacobian; glle, eimex: fail in their first step in PETSc 3.18;
    // alpha2 and discgrad crashed) or are not time-accurate (pseudo): refused before anything is written.
    TSType tt;
    PetscCall(TSGetType(ts, &tt));
    const char *const ok[] = {TSKDK,    TSKDKBLOCK, TSEULER, TSRK,    TSSSP,  TSBEULER, TSCN,
                              TSTHETA,  TSARKIMEX,  TSROSW,  TSALPHA, TSGLEE, TSBDF};
    std::string names;
    bool known = false;
    for (const char *o : ok) known = known || std::strcmp(tt, o) == 0, names += std::string(" ") + o;
    PetscCheck(known, comm_, PETSC_ERR_USER, "-ts_type %s: not supported here; one of:%s", tt, names.c_str());
  }
  { // the adaptive controllers' absolute tolerance -ts_atol, per block in the run's scales
    PetscReal atol, rtol;
    Vec vatol;
    PetscCall(TSGetTolerances(ts, &atol, nullptr, &rtol, nullptr));
    PetscCall(tolerance_vector(atol, &vatol));
    PetscCall(TSSetTolerances(ts, atol, vatol, rtol, nullptr));
    PetscCall(VecDestroy(&vatol));
  }
  {
    // Implicit TS types solve their stages with a matrix-free Newton-Krylov SNES (finite-difference
    // Jacobian products of the SPH right-hand side; no preconditioner unless -pc_type asks).
    TSType tt;
    PetscCall(TSGetType(ts, &tt));
    bool implicit = false;
    for (const char *ti : {TSTHETA, TSBEULER, TSCN, TSARKIMEX, TSBDF, TSALPHA, TSROSW})
      implicit = implicit || std::strcmp(tt, ti) == 0;
    if (implicit) {
      SNES snes;
      KSP ksp;
      PC pc;
      PetscBool user_pc;
      PetscCall(TSGetSNES(ts, &snes));
      PetscCall(SNESSetUseMatrixFree(snes, PETSC_TRUE, PETSC_FALSE)); // after SetFromOptions (DESIGN §12)
      PetscCall(SNESGetKSP(snes, &ksp));
      PetscCall(KSPGetPC(ksp, &pc));
      PetscCall(PetscOptionsHasName(nullptr, nullptr, "-pc_type", &user_pc));
      if (!user_pc) PetscCall(PCSetType(pc, PCNONE));
    }
  }
  PetscCall(TSKDKSetLayout(ts, D * r_.n));
  {
    TSType tt;
    PetscCall(TSGetType(ts, &tt));
    r_.kdk = std::strcmp(tt, TSKDK) == 0;
  }
  r_.ii_in_rhs = !r_.kdk; // kdk drifts with V solved once per step; other methods solve in every stage
  if (cfg_.ii && !cfg_.ii_mass_matrix && r_.kdk) PetscCall(TSKDKSetDrift(ts, drift_callback, this));
  PetscCheck(!(cfg_.ii && cfg_.ii_level == 1 && (!r_.kdk || cfg_.ii_mass_matrix)), comm_, PETSC_ERR_USER,
             "-ii_level 1 (implicit positions in the drift) needs -ts_type kdk and -ii_form filter");
  if (cfg_.block_steps) PetscCall(setup_block(ts));
  PetscCall(TSSetUp(ts));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// -ts_type kdk_block: what its active-subset evaluation supports (the rest is refused in one line,
/// before anything is written), its options and hooks.
template <int D> PetscErrorCode Simulation<D>::setup_block(TS ts) {
  PetscFunctionBeginUser;
  const SwitchModule &sw = switch_module(cfg_.av_switch);
  const ConductionModule &cm = conduction_module(cfg_.ac_type);
  std::string no; // the first option it cannot take, and why
  if (cfg_.ii) no = "-velocity_separation ii (its solves couple every particle)";
  else if (sw.update || sw.gradients)
    no = std::string("-av_switch ") + av_switch_name(cfg_.av_switch) + " (updated once per step from the gradient pass)";
  else if (cm.update || cm.gradients)
    no = std::string("-ac_type ") + ac_type_name(cfg_.ac_type) + " (updated once per step from the gradient pass)";
  else if (viscosity_module(cfg_.av_type).gradients)
    no = std::string("-av_type ") + av_type_name(cfg_.av_type) + " (needs the gradient pass)";
  else if (cfg_.gradient != GradientType::Kernel) no = "-sph_gradient corrected (needs the gradient pass)";
  else if (cfg_.av_reconstruct) no = "-av_reconstruct (needs the gradient pass)";
  else if (cfg_.regularise != Regularise::None) no = "-sph_regularise (a pass over every particle)";
  else if (cfg_.relaxing()) no = "the glass relaxation";
  else if (cfg_.formulation == Formulation::DISPH) // measured: Noh 2-D at t = 0.1, plateau 4.0 against kdk's 9.3
    no = "-sph_formulation disph (an inactive particle's energy density q is not predicted: its pressure lags)";
  PetscCheck(no.empty(), comm_, PETSC_ERR_USER,
             "-ts_type kdk_block: not with %s; use -ts_type kdk for it", no.c_str());
  KDKBlockSettings s;
  s.dim = D, s.n = r_.n;
  s.limiter = static_cast<int>(cfg_.block_limiter), s.levels = static_cast<int>(cfg_.block_levels);
  s.dt_max = cfg_.block_dt_max;
  s.hooks.rhs = block_rhs, s.hooks.neighbour_min = block_neighbour_min, s.hooks.ctx = this;
  s.stats = &r_.block_stats;
  PetscCall(TSKDKBlockSetup(ts, s));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template class Simulation<1>;
template class Simulation<2>;
template class Simulation<3>;

} // namespace run_detail
} // namespace sph
