// The run loop, its banner and progress line, the benchmark mode and the entry point.
#include "run/simulation_impl.hpp"

namespace sph {
namespace run_detail {

extern "C" void request_stop(int sig) {
  g_stop_signal = sig;
}

template <int D> PetscErrorCode Simulation<D>::banner() {
  PetscFunctionBeginUser;
  const HydroStats &s = r_.hydro.stats();
  std::string modules = "hydro(" + std::string(formulation_name(cfg_.formulation)) + ")";
  if (cfg_.av_type != AVType::None)
    modules += " viscosity(" + std::string(av_type_name(cfg_.av_type)) + ", alpha=" + std::to_string(cfg_.av_alpha).substr(0, 4) +
               ", switch=" + av_switch_name(cfg_.av_switch) + ")";
  bool mirror = false;
  for (int a = 0; a < D; ++a) mirror |= r_.box.mirror(a);
  if (mirror) modules += " walls(mirror ghosts)";
  if (r_.n_fixed > 0) modules += " walls(" + std::to_string(r_.n_fixed) + " fixed particles)";
  if (r_.body) modules += gravity_module(cfg_.gravity).banner(cfg_);
  if (cfg_.isothermal) modules += " eos(isothermal)";
  if (cfg_.gradient != GradientType::Kernel) {
    char b[80];
    std::snprintf(b, sizeof b, " gradient(%s, isotropy %g)", gradient_name(cfg_.gradient), cfg_.gradient_isotropy);
    modules += b;
  }
  if (cfg_.ambient_pressure > 0) {
    char b[80];
    std::snprintf(b, sizeof b, " ambient_pressure(%g)", cfg_.ambient_pressure);
    modules += b;
  }
  if (cfg_.ii) {
    char b[200];
    std::snprintf(b, sizeof b, " velocity_separation(ii, level %d, %s, lambda %g, %s operator, %s)", cfg_.ii_level,
                  cfg_.ii_mass_matrix ? "mass_matrix" : "filter", cfg_.ii_lambda,
                  cfg_.ii_assembled ? "assembled" : "shell",
                  cfg_.ii_preconditioner == "petsc" ? "PETSc preconditioner" : cfg_.ii_preconditioner.c_str());
    modules += b;
  }
  if (cfg_.ac_type != ACType::None) modules += " conduction(" + std::string(ac_type_name(cfg_.ac_type)) + ")";
  if (cfg_.units_cgs[0] != 1 || cfg_.units_cgs[1] != 1 || cfg_.units_cgs[2] != 1) {
    char b[120];
    std::snprintf(b, sizeof b, " units(%g cm, %g g, %g s per code unit)", cfg_.units_cgs[0], cfg_.units_cgs[1],
                  cfg_.units_cgs[2]);
    modules += b;
  }
  const std::string tstype = r_.stepper ? r_.stepper->describe() : "TS kdk";
  PetscCall(PetscPrintf(comm_,
                        "sph %s (%s): scene %s%s%s, %dD, %lld particles on %d rank%s (grid %dx%dx%d)\n"
                        "  formulation %s, kernel %s, eta %.4g: neighbours target %.1f, measured %.1f "
                        "(min %.0f, max %.0f)\n"
                        "  modules: %s\n  integrator: %s, cfl %.3g, t_end %.4g; output to %s\n"
                        "  build: -march=%s, pair selection %s\n",
                        kVersion, kGitHash, cfg_.scene.c_str(), cfg_.scene_variant.empty() ? "" : "/",
                        cfg_.scene_variant.c_str(), D, static_cast<long long>(r_.n_total), size_,
                        size_ > 1 ? "s" : "", r_.dom.procs[0], r_.dom.procs[1], r_.dom.procs[2],
                        formulation_name(cfg_.formulation), kernel_info(cfg_.kernel).name, cfg_.eta,
                        cfg_.target_neighbours(), s.neighbours_mean, s.neighbours_min, s.neighbours_max,
                        modules.c_str(), tstype.c_str(), cfg_.cfl, r_.t_end, cfg_.output_dir.c_str(), kArch,
                        simd::path_name(r_.hydro.simd_path())));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode Simulation<D>::progress(bool force) {
  PetscFunctionBeginUser;
  const double now = MPI_Wtime();
  int due = force || now - r_.last_progress >= cfg_.progress_interval;
  // The line needs a reduction, so all ranks must agree on printing it: rank 0's clock decides (each
  // rank's own clock let them disagree, and the unmatched MPI_Allreduce hung a 2-rank ring run).
  if (!force) PetscCallMPI(MPI_Bcast(&due, 1, MPI_INT, 0, comm_));
  if (!due) PetscFunctionReturn(PETSC_SUCCESS);
  r_.last_progress = now;
  const double run_wall = now - r_.wall_start - r_.wall_setup;
  double rate = run_wall > 0 ? static_cast<double>(r_.n_total) * (r_.step - r_.step0) / run_wall : 0;
  char block[64] = ""; // block time steps: the particles updated, the last substep's active share
  if (cfg_.block_steps) {
    long long up = r_.block_stats.updates;
    PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &up, 1, MPI_LONG_LONG, MPI_SUM, comm_));
    rate = run_wall > 0 ? static_cast<double>(up) / run_wall : 0;
    std::snprintf(block, sizeof block, "  active %.2f%% on %d levels",
                  100.0 * static_cast<double>(r_.block_stats.active_last) / static_cast<double>(r_.n_total),
                  r_.block_stats.bins_last);
  }
  const double eta = r_.t > r_.t_start ? run_wall * (r_.t_end - r_.t) / (r_.t - r_.t_start) : 0;
  long long redo = r_.hydro.stats().density_redo, gredo;
  PetscCallMPI(MPI_Allreduce(&redo, &gredo, 1, MPI_LONG_LONG, MPI_SUM, comm_));
  char imb[48] = "";
  if (size_ > 1) std::snprintf(imb, sizeof imb, "  imbalance %.3f", r_.imbalance);
  char fire[64] = "";
  if (r_.fire) std::snprintf(fire, sizeof fire, "  fire rms|a| %.3e (%lld stops, step x%.2f)", r_.fire_a_rms,
                              r_.fire->stops(), r_.fire->scale());
  PetscCall(PetscPrintf(comm_, "  t %.5g / %.5g  step %lld  dt %.3e (%s)  %.3e updates/s  h-redo %.1f%%%s%s%s  ETA %.0f s\n",
                        r_.t, r_.t_end, r_.step, r_.dt, r_.dt_reason.c_str(), rate, 100.0 * gredo / r_.n_total, block,
                        imb, fire, eta));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Before the first step: the integrator, the option check, the banner, the output directory, and the
/// initial outputs (or, after a restart, the stored schedule).
template <int D> PetscErrorCode Simulation<D>::start_run(double eps) {
  PetscFunctionBeginUser;
  PetscCall(create_integrator());
  PetscCheck(!cfg_.relax_fire || r_.kdk, comm_, PETSC_ERR_USER, "-relax_fire: needs -integrator ts -ts_type kdk");
  if (cfg_.relax_fire) r_.fire = std::make_unique<Fire>(cfg_.relax_fire_max_step);
  PetscCheck(cfg_.regularise != Regularise::Shift || r_.kdk, comm_, PETSC_ERR_USER,
             "-sph_regularise shift: needs -integrator ts -ts_type kdk");
  if (r_.restarted && r_.restart_kdk_valid && r_.ts()) PetscCall(r_.restart->install_kdk_cache());
  PetscCall(check_unused_options(comm_));
  PetscCall(banner());
  PetscCall(make_dirs(comm_, cfg_.output_dir));
  if (r_.ii) PetscCall(r_.ii->set_output_dir(cfg_.output_dir));
  PetscCall(r_.stops->check_ii_failure()); // the set-up solves
  if (!r_.restarted) {
    r_.next_output = cfg_.output_interval > 0 ? cfg_.output_interval : r_.t_end;
    r_.next_diag = cfg_.diagnostics_interval > 0 ? cfg_.diagnostics_interval : r_.t_end;
    r_.dt_adapt = r_.dt;
    PetscCall(r_.out->write_timeseries()); // before the snapshot, whose state then includes this sample
    PetscCall(r_.out->write_output(Output::Initial));
  } else {
    // The stored schedule, unless this run asks for another (or a later end time).
    if (!(cfg_.output_interval > 0)) r_.next_output = r_.t_end;
    else while (r_.next_output <= r_.t + eps) r_.next_output += cfg_.output_interval;
    if (!(cfg_.diagnostics_interval > 0)) r_.next_diag = r_.t_end;
    else while (r_.next_diag <= r_.t + eps) r_.next_diag += cfg_.diagnostics_interval;
    PetscCall(r_.restart->restart_timeseries());
  }
  r_.step0 = r_.step, r_.t_start = r_.t, r_.rhs0 = r_.rhs_evals;
  PetscCall(r_.stepper->monitor()); // the initial state, as TSSolve does
  r_.last_progress = r_.last_checkpoint = MPI_Wtime();
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// SIGUSR1 / SIGTERM end the run after the current step with a checkpoint.
template <int D> void Simulation<D>::install_stop_signals() {
  struct sigaction stop_action = {};
  stop_action.sa_handler = request_stop;
  sigemptyset(&stop_action.sa_mask);
  stop_action.sa_flags = SA_RESTART | SA_RESETHAND; // a second signal ends the process at once (a hung run)
  sigaction(SIGUSR1, &stop_action, nullptr);
  sigaction(SIGTERM, &stop_action, nullptr);
}

/// The step's explicit bound: CFL, energy, force (gravity included), or a fixed step; dt_reason_
/// names the one that set it.
template <int D> PetscErrorCode Simulation<D>::explicit_bound(double *bound) {
  PetscFunctionBeginUser;
  const HydroStats &hs = r_.hydro.stats();
  double dt = hs.dt_cfl;
  r_.dt_reason = "cfl";
  if (hs.dt_energy < dt) dt = hs.dt_energy, r_.dt_reason = "energy";
  if (hs.dt_force < dt) dt = hs.dt_force, r_.dt_reason = "force";
  if (r_.body && r_.dt_body < dt) dt = r_.dt_body, r_.dt_reason = "gravity";
  if (cfg_.ts_fixed_dt > 0) dt = cfg_.ts_fixed_dt, r_.dt_reason = "fixed";
  PetscCall(r_.stops->check_dt_min(dt, r_.dt_reason.c_str()));
  *bound = dt;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// What the step did: a failure stops the run with a snapshot; the time, the step taken, an adaptive
/// TS's next proposal; a step the method's error control cut is checked against -ts_dt_min and the
/// collapse test.
template <int D> PetscErrorCode Simulation<D>::finish_step(const StepRequest &req, const StepResult &res) {
  PetscFunctionBeginUser;
  if (!res.failure.empty()) PetscCall(r_.stops->stop_with_snapshot("%s", res.failure.c_str()));
  r_.t = res.t;
  r_.dt = r_.t - req.t;
  if (res.next_dt > 0) r_.dt_adapt = res.next_dt;
  if (res.shortened) {
    if (res.reason_adapt) r_.dt_reason = "adapt";
    PetscCall(r_.stops->check_dt_min(r_.dt, "adapt"));
    PetscCall(r_.stops->check_collapse(r_.dt, req.bound));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// -relax_fire, after a step: FIRE's mixing of the velocities with kdk's accelerations at the step's end
/// (unchanged by the mixing: the relaxation runs without viscosity's dependence on v being needed), and
/// the end of the run once the rms acceleration is below -relax_fire_tolerance.
template <int D> PetscErrorCode Simulation<D>::relax_step() {
  PetscFunctionBeginUser;
  Vec F;
  PetscBool valid;
  PetscCall(TSKDKGetCachedRHS(r_.ts(), &F, &valid));
  PetscCheck(valid, comm_, PETSC_ERR_PLIB, "-relax_fire: kdk has no derivative after its step");
  PetscScalar *u;
  const PetscScalar *f;
  PetscCall(VecGetArray(r_.U, &u));
  PetscCall(VecGetArrayRead(F, &f));
  double a_rms;
  PetscCall(r_.fire->after_step(comm_, r_.n, D, u + D * r_.n, f + D * r_.n, &a_rms));
  PetscCall(VecRestoreArrayRead(F, &f));
  PetscCall(VecRestoreArray(r_.U, &u));
  r_.fire_a_rms = a_rms;
  r_.relaxed = cfg_.relax_fire_tolerance > 0 && a_rms < cfg_.relax_fire_tolerance;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// After a step: the switches, periodic wrapping, migration, rebalancing and reordering (the
/// integrator restarted where the state changed outside it), the energy record.
template <int D> PetscErrorCode Simulation<D>::reorganise_after_step(bool switch_updates, double eps) {
  PetscFunctionBeginUser;
  // A method for which a changed state costs a restart (SUNDIALS) has periodic coordinates wrapped
  // only when the particles are reorganised or written anyway (the RHS wraps them itself).
  const bool lazy = r_.stepper->changes_restart();
  bool migrate = false, changed = false;
  PetscCall(r_.rhs->update_switches(r_.dt));
  PetscCall(r_.rhs->post_step(!lazy, &migrate, &changed));
  // Block time steps: the particles are reorganised only between cycles (a particle that strays
  // meanwhile deepens the halo by its overhang), and the totals taken there.
  const bool sync = r_.stepper->synchronised();
  bool rebalance = false;
  if (sync && size_ > 1 && cfg_.balance_interval > 0 && r_.step % cfg_.balance_interval == 0) {
    PetscCall(Domain::imbalance(comm_, r_.n, &r_.imbalance));
    rebalance = r_.imbalance > cfg_.balance_threshold;
  }
  const bool sort = cfg_.sort_interval > 0 && (cfg_.block_steps || r_.step % cfg_.sort_interval == 0); // (block: each cycle)
  if (sync && (migrate || rebalance || sort)) {
    if (lazy) PetscCall(r_.rhs->post_step(true, &migrate, &changed));
    PetscCall(r_.stepper->set_time(r_.t));
    PetscCall(r_.setup->rebuild(migrate, rebalance));
    if (size_ > 1) {
      PetscCall(Domain::imbalance(comm_, r_.n, &r_.imbalance));
      r_.imbalance_max = std::max(r_.imbalance_max, r_.imbalance);
    }
  } else if (changed || switch_updates) {
    PetscCall(r_.stepper->state_changed(r_.t));
  }
  if (sync) {
    Totals now;
    PetscCall(r_.rhs->totals(&now));
    r_.max_energy_drift = std::max(r_.max_energy_drift, std::fabs(now.energy() - r_.initial.energy()) /
                                                        std::fabs(r_.initial.energy()));
  }
  if (lazy && ((r_.t >= r_.next_output - eps && r_.t < r_.t_end - eps) || r_.t >= r_.t_end - eps)) {
    PetscCall(r_.rhs->post_step(true, &migrate, &changed)); // snapshots hold wrapped coordinates
    if (changed) PetscCall(r_.stepper->state_changed(r_.t));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// The outputs due at this time (time series first: a snapshot at the same time then holds the sample
/// in its state -- the scene's history, the run's maxima -- which a restart from it does not take
/// again), the progress line, and a checkpoint or an early stop (*stopped).
template <int D> PetscErrorCode Simulation<D>::outputs_after_step(double eps, double step_start, bool *stopped) {
  PetscFunctionBeginUser;
  *stopped = false;
  if (r_.t >= r_.next_diag - eps && r_.t < r_.t_end - eps) {
    PetscCall(r_.out->write_timeseries());
    while (r_.next_diag <= r_.t + eps) r_.next_diag += cfg_.diagnostics_interval;
  }
  if (r_.t >= r_.next_output - eps && r_.t < r_.t_end - eps) {
    r_.next_output += cfg_.output_interval; // before the write: the snapshot stores the schedule
    PetscCall(r_.out->write_output(Output::Regular));
  }
  PetscCall(progress(cfg_.progress_interval <= 0));
  if (r_.t < r_.t_end - eps && (cfg_.max_steps < 0 || r_.step < cfg_.max_steps)) {
    PetscCall(r_.restart->checkpoint());
    std::string why;
    PetscCall(r_.stops->stop_requested(MPI_Wtime() - step_start, &why));
    if (!why.empty()) {
      PetscCall(r_.stops->stop_early(why));
      *stopped = true;
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Block time steps: the time series rows due within the step about to be taken (before its end, or at
/// its end when that is not a synchronisation point), from the state predicted to each row's time.
template <int D> PetscErrorCode Simulation<D>::predicted_rows(const StepRequest &req, double eps) {
  PetscFunctionBeginUser;
  // (a row at the end of a step that lands on an output time is written from its synchronised state)
  const double upto = std::min(req.landing ? req.t + req.dt - eps : req.t + req.dt + eps, r_.t_end - eps);
  if (!(cfg_.diagnostics_interval > 0) || !(r_.next_diag < upto)) PetscFunctionReturn(PETSC_SUCCESS);
  Vec saved;
  PetscCall(VecDuplicate(r_.U, &saved));
  PetscCall(VecCopy(r_.U, saved));
  const double t_now = r_.t;
  while (r_.next_diag < upto) {
    r_.t = std::max(r_.next_diag, t_now);
    PetscCall(r_.stepper->predict(r_.t, r_.U));
    PetscCall(r_.out->write_timeseries());
    PetscCall(VecCopy(saved, r_.U));
    r_.next_diag += cfg_.diagnostics_interval;
  }
  r_.t = t_now;
  PetscCall(VecDestroy(&saved));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// The run: steps from the explicit bounds (an adaptive method may take less), landing exactly on
/// every output and diagnostics time, until -ts_max_time or -ts_max_steps; then the final outputs.
template <int D> PetscErrorCode Simulation<D>::run() {
  PetscFunctionBeginUser;
  // Time comparisons relative to the run's length, whatever the time unit (an absolute floor of 1e-12
  // stopped a run to 3e-17 Gyr before its first step).
  const double eps = 1e-12 * (r_.t_end > 0 ? r_.t_end : 1.0);
  PetscCall(start_run(eps));
  bool adaptive = false;
  PetscCall(r_.stepper->adaptive(&adaptive));
  // Switches updated once per step change the state outside an integrator's knowledge.
  const bool switch_updates = switch_module(cfg_.av_switch).update || conduction_module(cfg_.ac_type).update;
  install_stop_signals();
  while (r_.t < r_.t_end - eps && (cfg_.max_steps < 0 || r_.step < cfg_.max_steps) && !r_.relaxed) {
    const double step_start = MPI_Wtime();
    StepRequest req;
    req.t = r_.t, req.eps = eps, req.adaptive = adaptive;
    // Block time steps synchronise at the outputs and the end; their time series rows in between are
    // written from the state predicted to the row's time (predicted_rows).
    req.target = cfg_.block_steps ? std::min(r_.next_output, r_.t_end) : std::min({r_.next_output, r_.next_diag, r_.t_end});
    bool owns = false;
    PetscCall(r_.stepper->own_step(req.target, &owns, &req.dt, &req.landing));
    if (owns) { // block time steps: the step to the next end of a particle's step
      req.bound = req.dt, r_.dt_reason = req.landing ? "output" : "block";
      PetscCall(r_.stops->check_dt_min(req.dt, r_.dt_reason.c_str()));
      PetscCall(predicted_rows(req, eps));
    } else {
      PetscCall(explicit_bound(&req.bound));
      req.dt = req.bound;
      if (r_.fire) req.dt *= r_.fire->scale(), r_.dt_reason = "fire";
      if (adaptive && r_.stepper->follows_proposal() && r_.dt_adapt < req.dt) req.dt = r_.dt_adapt, r_.dt_reason = "adapt";
      if (r_.t + req.dt >= req.target - 1e-3 * req.dt) req.dt = req.target - r_.t, r_.dt_reason = "output", req.landing = true;
    }
    r_.dt = req.dt;
    r_.want_disorder = req.landing; // every time series row is written at a step's target
    StepResult res;
    PetscCall(PetscLogEventBegin(log_events().integrate, 0, 0, 0, 0));
    PetscCall(r_.stepper->advance(req, &res));
    PetscCall(PetscLogEventEnd(log_events().integrate, 0, 0, 0, 0));
    PetscCall(finish_step(req, res));
    if (r_.fire) PetscCall(relax_step());
    if (cfg_.regularise == Regularise::Shift) PetscCall(r_.rhs->shift_particles());
    const double target = req.target;
    PetscCall(r_.stops->check_ii_failure());
    if (std::fabs(r_.t - target) < 1e-9 * std::fabs(target)) r_.t = target;
    ++r_.step;
    if (r_.step == cfg_.test_nan_step) PetscCall(r_.rhs->inject_nan(cfg_.test_nan_id));
    PetscCall(reorganise_after_step(switch_updates, eps));
    bool stopped;
    PetscCall(outputs_after_step(eps, step_start, &stopped));
    if (stopped) PetscFunctionReturn(PETSC_SUCCESS);
  }
  // Final state: consistent derived fields, snapshot, diagnostics.
  if (r_.stepper->changes_restart()) { // the state the lazy method left unwrapped
    bool m = false, c = false;
    PetscCall(r_.rhs->post_step(true, &m, &c));
  }
  PetscCall(r_.out->write_timeseries());
  PetscCall(r_.out->write_output(Output::Final));
  PetscCall(progress(true));
  PetscCall(r_.stepper->view()); // -ts_view, as at the end of TSSolve
  PetscCall(r_.summary->write_summary());
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode Simulation<D>::bench() {
  PetscFunctionBeginUser;
  // Re-evaluate the RHS on the converged initial state; report density+force throughput.
  PetscCall(banner());
  const int reps = cfg_.bench_rhs;
  const double t0 = MPI_Wtime();
  for (int r = 0; r < reps; ++r) PetscCall(r_.rhs->evaluate(r_.U, r_.F, r_.t));
  const double wall = MPI_Wtime() - t0;
  long long pairs = r_.hydro.stats().pairs, gpairs;
  PetscCallMPI(MPI_Allreduce(&pairs, &gpairs, 1, MPI_LONG_LONG, MPI_SUM, comm_));
  const double bytes0 = r_.hydro.stats().bytes_halo;
  PetscCall(r_.rhs->evaluate(r_.U, r_.F, r_.t));
  const double bytes_per_eval = r_.hydro.stats().bytes_halo - bytes0;
  PetscCall(PetscPrintf(comm_,
                        "bench: %d RHS evaluations of %lld particles in %.3f s: %.4g particle-updates/s "
                        "(density+force), %.4g force pairs/s, %.1f neighbours, %lld redone, halo %.4g "
                        "bytes/evaluation on rank 0\n",
                        reps, static_cast<long long>(r_.n_total), wall, reps * static_cast<double>(r_.n_total) / wall,
                        reps * static_cast<double>(gpairs) / wall, r_.hydro.stats().neighbours_mean,
                        r_.hydro.stats().density_redo, bytes_per_eval));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode run_dim(MPI_Comm comm, const Config &cfg, const Scene &scene) {
  PetscFunctionBeginUser;
  auto sim = std::make_unique<Simulation<D>>(comm, cfg, scene);
  PetscCall(sim->setup());
  if (cfg.bench_rhs > 0) PetscCall(sim->bench());
  else PetscCall(sim->run());
  PetscFunctionReturn(PETSC_SUCCESS);
}

template PetscErrorCode run_dim<1>(MPI_Comm, const Config &, const Scene &);
template PetscErrorCode run_dim<2>(MPI_Comm, const Config &, const Scene &);
template PetscErrorCode run_dim<3>(MPI_Comm, const Config &, const Scene &);
template class Simulation<1>;
template class Simulation<2>;
template class Simulation<3>;

} // namespace run_detail

PetscErrorCode run_simulation(MPI_Comm comm, const Config &cfg, const Scene &scene) {
  PetscFunctionBeginUser;
  PetscCall(register_kdk());
  PetscCall(register_log_events());
  if (cfg.dim == 1) PetscCall(run_detail::run_dim<1>(comm, cfg, scene));
  else if (cfg.dim == 2) PetscCall(run_detail::run_dim<2>(comm, cfg, scene));
  else PetscCall(run_detail::run_dim<3>(comm, cfg, scene));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace sph
