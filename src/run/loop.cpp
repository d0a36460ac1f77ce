// The run loop, its banner and progress line, the benchmark mode and the entry point.
#include "run/simulation_impl.hpp"

namespace sph {
namespace run_detail {

extern "C" void request_stop(int sig) {
  g_stop_signal = sig;
}

template <int D> PetscErrorCode Simulation<D>::banner() {
  PetscFunctionBeginUser;
  const HydroStats &s = hydro_.stats();
  std::string modules = "hydro(" + std::string(formulation_name(cfg_.formulation)) + ")";
  if (cfg_.av_type != AVType::None)
    modules += " viscosity(" + std::string(av_type_name(cfg_.av_type)) + ", alpha=" + std::to_string(cfg_.av_alpha).substr(0, 4) +
               ", switch=" + av_switch_name(cfg_.av_switch) + ")";
  bool mirror = false;
  for (int a = 0; a < D; ++a) mirror |= box_.mirror(a);
  if (mirror) modules += " walls(mirror ghosts)";
  if (n_fixed_ > 0) modules += " walls(" + std::to_string(n_fixed_) + " fixed particles)";
  if (body_) modules += gravity_module(cfg_.gravity).banner(cfg_);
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
  const std::string tstype = stepper_ ? stepper_->describe() : "TS kdk";
  PetscCall(PetscPrintf(comm_,
                        "sph %s (%s): scene %s%s%s, %dD, %lld particles on %d rank%s (grid %dx%dx%d)\n"
                        "  formulation %s, kernel %s, eta %.4g: neighbours target %.1f, measured %.1f "
                        "(min %.0f, max %.0f)\n"
                        "  modules: %s\n  integrator: %s, cfl %.3g, t_end %.4g; output to %s\n"
                        "  build: -march=%s, pair selection %s\n",
                        kVersion, kGitHash, cfg_.scene.c_str(), cfg_.scene_variant.empty() ? "" : "/",
                        cfg_.scene_variant.c_str(), D, static_cast<long long>(n_total_), size_,
                        size_ > 1 ? "s" : "", dom_.procs[0], dom_.procs[1], dom_.procs[2],
                        formulation_name(cfg_.formulation), kernel_info(cfg_.kernel).name, cfg_.eta,
                        cfg_.target_neighbours(), s.neighbours_mean, s.neighbours_min, s.neighbours_max,
                        modules.c_str(), tstype.c_str(), cfg_.cfl, t_end_, cfg_.output_dir.c_str(), kArch,
                        simd::path_name(hydro_.simd_path())));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode Simulation<D>::progress(bool force) {
  PetscFunctionBeginUser;
  const double now = MPI_Wtime();
  int due = force || now - last_progress_ >= cfg_.progress_interval;
  // The line needs a reduction, so all ranks must agree on printing it: rank 0's clock decides (each
  // rank's own clock let them disagree, and the unmatched MPI_Allreduce hung a 2-rank ring run).
  if (!force) PetscCallMPI(MPI_Bcast(&due, 1, MPI_INT, 0, comm_));
  if (!due) PetscFunctionReturn(PETSC_SUCCESS);
  last_progress_ = now;
  const double run_wall = now - wall_start_ - wall_setup_;
  const double rate = run_wall > 0 ? static_cast<double>(n_total_) * (step_ - step0_) / run_wall : 0;
  const double eta = t_ > t_start_ ? run_wall * (t_end_ - t_) / (t_ - t_start_) : 0;
  long long redo = hydro_.stats().density_redo, gredo;
  PetscCallMPI(MPI_Allreduce(&redo, &gredo, 1, MPI_LONG_LONG, MPI_SUM, comm_));
  char imb[48] = "";
  if (size_ > 1) std::snprintf(imb, sizeof imb, "  imbalance %.3f", imbalance_);
  PetscCall(PetscPrintf(comm_, "  t %.5g / %.5g  step %lld  dt %.3e (%s)  %.3e updates/s  h-redo %.1f%%%s  ETA %.0f s\n",
                        t_, t_end_, step_, dt_, dt_reason_.c_str(), rate, 100.0 * gredo / n_total_, imb, eta));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Before the first step: the integrator, the option check, the banner, the output directory, and the
/// initial outputs (or, after a restart, the stored schedule).
template <int D> PetscErrorCode Simulation<D>::start_run(double eps) {
  PetscFunctionBeginUser;
  PetscCall(create_integrator());
  if (restarted_ && restart_kdk_valid_ && ts()) PetscCall(install_kdk_cache());
  PetscCall(check_unused_options(comm_));
  PetscCall(banner());
  PetscCall(make_dirs(comm_, cfg_.output_dir));
  if (ii_) PetscCall(ii_->set_output_dir(cfg_.output_dir));
  PetscCall(check_ii_failure()); // the set-up solves
  if (!restarted_) {
    next_output_ = cfg_.output_interval > 0 ? cfg_.output_interval : t_end_;
    next_diag_ = cfg_.diagnostics_interval > 0 ? cfg_.diagnostics_interval : t_end_;
    dt_adapt_ = dt_;
    PetscCall(write_timeseries()); // before the snapshot, whose state then includes this sample
    PetscCall(write_output(Output::Initial));
  } else {
    // The stored schedule, unless this run asks for another (or a later end time).
    if (!(cfg_.output_interval > 0)) next_output_ = t_end_;
    else while (next_output_ <= t_ + eps) next_output_ += cfg_.output_interval;
    if (!(cfg_.diagnostics_interval > 0)) next_diag_ = t_end_;
    else while (next_diag_ <= t_ + eps) next_diag_ += cfg_.diagnostics_interval;
    PetscCall(restart_timeseries());
  }
  step0_ = step_, t_start_ = t_, rhs0_ = rhs_evals_;
  PetscCall(stepper_->monitor()); // the initial state, as TSSolve does
  last_progress_ = last_checkpoint_ = MPI_Wtime();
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
  const HydroStats &hs = hydro_.stats();
  double dt = hs.dt_cfl;
  dt_reason_ = "cfl";
  if (hs.dt_energy < dt) dt = hs.dt_energy, dt_reason_ = "energy";
  if (hs.dt_force < dt) dt = hs.dt_force, dt_reason_ = "force";
  if (body_ && dt_body_ < dt) dt = dt_body_, dt_reason_ = "gravity";
  if (cfg_.ts_fixed_dt > 0) dt = cfg_.ts_fixed_dt, dt_reason_ = "fixed";
  PetscCall(check_dt_min(dt, dt_reason_.c_str()));
  *bound = dt;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// What the step did: a failure stops the run with a snapshot; the time, the step taken, an adaptive
/// TS's next proposal; a step the method's error control cut is checked against -ts_dt_min and the
/// collapse test.
template <int D> PetscErrorCode Simulation<D>::finish_step(const StepRequest &req, const StepResult &res) {
  PetscFunctionBeginUser;
  if (!res.failure.empty()) PetscCall(stop_with_snapshot("%s", res.failure.c_str()));
  t_ = res.t;
  dt_ = t_ - req.t;
  if (res.next_dt > 0) dt_adapt_ = res.next_dt;
  if (res.shortened) {
    if (res.reason_adapt) dt_reason_ = "adapt";
    PetscCall(check_dt_min(dt_, "adapt"));
    PetscCall(check_collapse(dt_, req.bound));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// After a step: the switches, periodic wrapping, migration, rebalancing and reordering (the
/// integrator restarted where the state changed outside it), the energy record.
template <int D> PetscErrorCode Simulation<D>::reorganise_after_step(bool switch_updates, double eps) {
  PetscFunctionBeginUser;
  // A method for which a changed state costs a restart (SUNDIALS) has periodic coordinates wrapped
  // only when the particles are reorganised or written anyway (the RHS wraps them itself).
  const bool lazy = stepper_->changes_restart();
  bool migrate = false, changed = false;
  PetscCall(update_switches(dt_));
  PetscCall(post_step(!lazy, &migrate, &changed));
  bool rebalance = false;
  if (size_ > 1 && cfg_.balance_interval > 0 && step_ % cfg_.balance_interval == 0) {
    PetscCall(Domain::imbalance(comm_, n_, &imbalance_));
    rebalance = imbalance_ > cfg_.balance_threshold;
  }
  if (migrate || rebalance || (cfg_.sort_interval > 0 && step_ % cfg_.sort_interval == 0)) {
    if (lazy) PetscCall(post_step(true, &migrate, &changed));
    PetscCall(stepper_->set_time(t_));
    PetscCall(rebuild(migrate, rebalance));
    if (size_ > 1) {
      PetscCall(Domain::imbalance(comm_, n_, &imbalance_));
      imbalance_max_ = std::max(imbalance_max_, imbalance_);
    }
  } else if (changed || switch_updates) {
    PetscCall(stepper_->state_changed(t_));
  }
  Totals now;
  PetscCall(totals(&now));
  max_energy_drift_ = std::max(max_energy_drift_, std::fabs(now.energy() - initial_.energy()) /
                                                      std::fabs(initial_.energy()));
  if (lazy && ((t_ >= next_output_ - eps && t_ < t_end_ - eps) || t_ >= t_end_ - eps)) {
    PetscCall(post_step(true, &migrate, &changed)); // snapshots hold wrapped coordinates
    if (changed) PetscCall(stepper_->state_changed(t_));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// The outputs due at this time (time series first: a snapshot at the same time then holds the sample
/// in its state -- the scene's history, the run's maxima -- which a restart from it does not take
/// again), the progress line, and a checkpoint or an early stop (*stopped).
template <int D> PetscErrorCode Simulation<D>::outputs_after_step(double eps, double step_start, bool *stopped) {
  PetscFunctionBeginUser;
  *stopped = false;
  if (t_ >= next_diag_ - eps && t_ < t_end_ - eps) {
    PetscCall(write_timeseries());
    while (next_diag_ <= t_ + eps) next_diag_ += cfg_.diagnostics_interval;
  }
  if (t_ >= next_output_ - eps && t_ < t_end_ - eps) {
    next_output_ += cfg_.output_interval; // before the write: the snapshot stores the schedule
    PetscCall(write_output(Output::Regular));
  }
  PetscCall(progress(cfg_.progress_interval <= 0));
  if (t_ < t_end_ - eps && (cfg_.max_steps < 0 || step_ < cfg_.max_steps)) {
    PetscCall(checkpoint());
    std::string why;
    PetscCall(stop_requested(MPI_Wtime() - step_start, &why));
    if (!why.empty()) {
      PetscCall(stop_early(why));
      *stopped = true;
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// The run: steps from the explicit bounds (an adaptive method may take less), landing exactly on
/// every output and diagnostics time, until -ts_max_time or -ts_max_steps; then the final outputs.
template <int D> PetscErrorCode Simulation<D>::run() {
  PetscFunctionBeginUser;
  // Time comparisons relative to the run's length, whatever the time unit (an absolute floor of 1e-12
  // stopped a run to 3e-17 Gyr before its first step).
  const double eps = 1e-12 * (t_end_ > 0 ? t_end_ : 1.0);
  PetscCall(start_run(eps));
  bool adaptive = false;
  PetscCall(stepper_->adaptive(&adaptive));
  // Switches updated once per step change the state outside an integrator's knowledge.
  const bool switch_updates = switch_module(cfg_.av_switch).update || cfg_.ac_type == ACType::Sphenix;
  install_stop_signals();
  while (t_ < t_end_ - eps && (cfg_.max_steps < 0 || step_ < cfg_.max_steps)) {
    const double step_start = MPI_Wtime();
    StepRequest req;
    req.t = t_, req.eps = eps, req.adaptive = adaptive;
    PetscCall(explicit_bound(&req.bound));
    req.dt = req.bound;
    if (adaptive && stepper_->follows_proposal() && dt_adapt_ < req.dt) req.dt = dt_adapt_, dt_reason_ = "adapt";
    req.target = std::min({next_output_, next_diag_, t_end_});
    if (t_ + req.dt >= req.target - 1e-3 * req.dt) req.dt = req.target - t_, dt_reason_ = "output", req.landing = true;
    dt_ = req.dt;
    StepResult res;
    PetscCall(PetscLogEventBegin(log_events().integrate, 0, 0, 0, 0));
    PetscCall(stepper_->advance(req, &res));
    PetscCall(PetscLogEventEnd(log_events().integrate, 0, 0, 0, 0));
    PetscCall(finish_step(req, res));
    const double target = req.target;
    PetscCall(check_ii_failure());
    if (std::fabs(t_ - target) < 1e-9 * std::fabs(target)) t_ = target;
    ++step_;
    PetscCall(reorganise_after_step(switch_updates, eps));
    bool stopped;
    PetscCall(outputs_after_step(eps, step_start, &stopped));
    if (stopped) PetscFunctionReturn(PETSC_SUCCESS);
  }
  // Final state: consistent derived fields, snapshot, diagnostics.
  if (stepper_->changes_restart()) { // the state the lazy method left unwrapped
    bool m = false, c = false;
    PetscCall(post_step(true, &m, &c));
  }
  PetscCall(write_timeseries());
  PetscCall(write_output(Output::Final));
  PetscCall(progress(true));
  PetscCall(stepper_->view()); // -ts_view, as at the end of TSSolve
  PetscCall(write_summary());
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode Simulation<D>::bench() {
  PetscFunctionBeginUser;
  // Re-evaluate the RHS on the converged initial state; report density+force throughput.
  PetscCall(banner());
  const int reps = cfg_.bench_rhs;
  const double t0 = MPI_Wtime();
  for (int r = 0; r < reps; ++r) PetscCall(evaluate(U_, F_, t_));
  const double wall = MPI_Wtime() - t0;
  long long pairs = hydro_.stats().pairs, gpairs;
  PetscCallMPI(MPI_Allreduce(&pairs, &gpairs, 1, MPI_LONG_LONG, MPI_SUM, comm_));
  const double bytes0 = hydro_.stats().bytes_halo;
  PetscCall(evaluate(U_, F_, t_));
  const double bytes_per_eval = hydro_.stats().bytes_halo - bytes0;
  PetscCall(PetscPrintf(comm_,
                        "bench: %d RHS evaluations of %lld particles in %.3f s: %.4g particle-updates/s "
                        "(density+force), %.4g force pairs/s, %.1f neighbours, %lld redone, halo %.4g "
                        "bytes/evaluation on rank 0\n",
                        reps, static_cast<long long>(n_total_), wall, reps * static_cast<double>(n_total_) / wall,
                        reps * static_cast<double>(gpairs) / wall, hydro_.stats().neighbours_mean,
                        hydro_.stats().density_redo, bytes_per_eval));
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
