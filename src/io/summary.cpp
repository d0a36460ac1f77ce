// summary.json: the run's errors, conservation, method and cost.
#include "run/simulation_impl.hpp"

namespace sph {
namespace run_detail {

template <int D> PetscErrorCode RunSummary<D>::write_summary() {
  PetscFunctionBeginUser;
  const double wall = MPI_Wtime() - r_.wall_start;
  Totals fin;
  PetscCall(r_.rhs->totals(&fin));
  // Scene diagnostics on the final state.
  PetscCall(r_.with_view([&](const ParticleView &p) { return scene_.diagnostics(comm_, cfg_, r_.box, p, r_.t, r_.errors); }));
  long long redo[2] = {r_.redo_total, r_.density_total};
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, redo, 2, MPI_LONG_LONG, MPI_SUM, comm_));
  KDKBlockStats block = r_.block_stats; // the local counters summed over the ranks
  if (cfg_.block_steps) {
    PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &block.updates, 1, MPI_LONG_LONG, MPI_SUM, comm_));
    PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &block.wakeups, 1, MPI_LONG_LONG, MPI_SUM, comm_));
    PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, block.steps_per_level.data(), static_cast<int>(block.steps_per_level.size()),
                               MPI_LONG_LONG, MPI_SUM, comm_));
  }
  if (rank_ != 0) PetscFunctionReturn(PETSC_SUCCESS);
  const HydroStats &s = r_.hydro.stats();
  Json j = Json::object();
  j.set("code", "sph");
  j.set("version", kVersion);
  j.set("git", kGitHash);
  {
    Json libs = Json::object();
    for (const auto &lv : library_versions()) libs.set(lv.first, lv.second);
    j.set("libraries", libs);
    Json build = Json::object();
    build.set("arch", kArch);
    build.set("simd", simd::path_name(r_.hydro.simd_path()));
    j.set("build", build);
  }
  j.set("scene", cfg_.scene);
  if (r_.stopped_early) j.set("stopped", r_.stopped); // stopped early, restartable (-wall_time_limit, signals)
  if (!cfg_.scene_variant.empty()) j.set("scene_variant", cfg_.scene_variant);
  if (cfg_.scene_jitter > 0) {
    j.set("scene_jitter", cfg_.scene_jitter);
    j.set("scene_seed", cfg_.scene_seed);
  }
  j.set("dim", D);
  j.set("resolution", cfg_.resolution);
  j.set("n_particles", static_cast<long long>(r_.n_total));
  j.set("ranks", size_);
  j.set("process_grid", std::to_string(r_.dom.procs[0]) + "x" + std::to_string(r_.dom.procs[1]) + "x" +
                            std::to_string(r_.dom.procs[2]));
  j.set("time", r_.t);
  j.set("steps", r_.step);
  j.set("rhs_evaluations", r_.rhs_evals);
  j.set("wall_seconds", wall);
  const double run_wall = wall - r_.wall_setup;
  j.set("setup_seconds", r_.wall_setup);
  // (block time steps: the particles actually updated)
  const double updates = cfg_.block_steps ? static_cast<double>(block.updates)
                                          : static_cast<double>(r_.n_total) * (r_.step - r_.step0);
  j.set("particle_updates_per_second", run_wall > 0 ? updates / run_wall : 0.0);
  if (r_.restarted) j.set("restarted_from", cfg_.restart);
  Json &m = j.child("method");
  summary_method(m, s);
  // Trade data (DESIGN §7, issue 5): what the integrator cost.
  PetscCall(summary_integrator(j.child("integrator"), m, wall));
  if (r_.ii) r_.ii->summary(j.child("velocity_separation"), m);
  if (cfg_.block_steps) PetscCall(summary_block(j.child("block_steps"), m, block));
  j.set("errors", r_.errors);
  if (cfg_.ambient_pressure > 0) {
    Json &a = j.child("ambient_pressure"); // P_b itself is method.eos_ambient_pressure
    a.set("tension_fraction_max", r_.ambient_tension_max);
    a.set("tension_first_time", r_.ambient_tension_time);
  }
  summary_conservation(j.child("conservation"), fin);
  Json &tm = j.child("timing");
  tm.set("rhs_seconds", r_.time_rhs);
  tm.set("rebuild_seconds", r_.time_rebuild);
  tm.set("output_seconds", r_.time_output);
  tm.set("output_bytes", r_.bytes_output);
  tm.set("migrations", r_.migrations);
  tm.set("migrate_seconds", r_.time_migrate);
  tm.set("rebalances", r_.rebalances);
  // Share of the density evaluations whose predicted support radius failed the Newton check (the
  // robust per-particle path then runs): the cost of the H prediction.
  tm.set("density_redo_fraction",
         redo[1] > 0 ? static_cast<double>(redo[0]) / static_cast<double>(redo[1]) : 0.0);
  j.set("imbalance", r_.imbalance);
  j.set("imbalance_max", r_.imbalance_max);
  tm.set("halo_bytes_sent_rank0", s.bytes_halo);
  const std::string path = cfg_.output_dir + "/summary.json";
  PetscCall(write_json_file(path, j));
  PetscCall(print_phase_times(wall));
  PetscCall(PetscPrintf(PETSC_COMM_SELF, "summary: %s\nsnapshots: %s/snapshot_0000.h5 ... snapshot_%04d.h5\n",
                        path.c_str(), cfg_.output_dir.c_str(), r_.snapshot_index - 1));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// summary.json's "block_steps" (-ts_type kdk_block): the particle updates against the global-step
/// equivalent (every particle at every substep), the wake-ups, the steps taken on each level; and
/// block_steps.csv, one row per substep: its time, active particles and the particles on each level.
template <int D>
PetscErrorCode RunSummary<D>::summary_block(Json &b, Json &m, const KDKBlockStats &st) const {
  PetscFunctionBeginUser;
  m.set("ts_block_limiter", static_cast<long long>(cfg_.block_limiter));
  m.set("ts_block_levels", static_cast<long long>(cfg_.block_levels));
  if (cfg_.block_dt_max > 0) m.set("ts_block_dt_max", cfg_.block_dt_max);
  b.set("cycles", st.cycles);
  b.set("substeps", st.substeps);
  b.set("particle_updates", st.updates);
  // (the first evaluation of every particle counts in both, as kdk's first evaluation)
  const double every = static_cast<double>(r_.n_total) * static_cast<double>(st.substeps + st.full);
  b.set("particle_updates_every_substep", every);
  b.set("update_fraction", every > 0 ? static_cast<double>(st.updates) / every : 0.0);
  b.set("wakeups", st.wakeups);
  int deepest = 0;
  for (size_t l = 0; l < st.steps_per_level.size(); ++l)
    if (st.steps_per_level[l] > 0) deepest = static_cast<int>(l);
  Json levels = Json::array();
  for (int l = 0; l <= deepest; ++l) levels.push(Json::integer(st.steps_per_level[l]));
  b.set("steps_per_level", levels); // level l: steps of cycle / 2^l
  if (cfg_.test_block_frame) b.set("frame_check_max_rel_difference", r_.block_frame_error);
  const std::string path = cfg_.output_dir + "/block_steps.csv";
  std::ofstream out(path);
  out << "time,active";
  for (int l = 0; l <= deepest; ++l) out << ",level_" << l;
  out << "\n";
  char buf[32];
  for (const KDKBlockStats::Row &row : st.rows) {
    std::snprintf(buf, sizeof buf, "%.12g", row.t);
    out << buf << "," << row.active;
    for (int l = 0; l <= deepest; ++l) out << "," << (l < static_cast<int>(row.occupancy.size()) ? row.occupancy[l] : 0);
    out << "\n";
  }
  PetscCheck(out.good(), PETSC_COMM_SELF, PETSC_ERR_FILE_WRITE, "cannot write %s", path.c_str());
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// summary.json's "method": the schemes and their settings as this run used them.
template <int D> void RunSummary<D>::summary_method(Json &m, const HydroStats &s) const {
  m.set("formulation", formulation_name(cfg_.formulation));
  m.set("kernel", kernel_info(cfg_.kernel).name);
  m.set("eta", cfg_.eta);
  m.set("neighbours_target", cfg_.target_neighbours());
  m.set("neighbours_mean", s.neighbours_mean);
  m.set("h_tolerance", cfg_.h_tolerance);
  m.set("h_predict", h_predict_name(cfg_.h_predict));
  m.set("gamma", cfg_.gamma);
  m.set("av_type", av_type_name(cfg_.av_type));
  m.set("av_alpha", cfg_.av_alpha);
  m.set("av_beta", cfg_.av_beta);
  m.set("av_switch", av_switch_name(cfg_.av_switch));
  m.set("cfl", cfg_.cfl);
  m.set("integrator", integrator_name(cfg_.integrator));
  m.set("cfl_energy", cfg_.cfl_energy);
  m.set("cfl_force", cfg_.cfl_force);
  if (cfg_.ts_fixed_dt > 0) m.set("ts_fixed_dt", cfg_.ts_fixed_dt);
  if (alpha_is_state(cfg_.av_switch)) {
    m.set("av_alpha_min", cfg_.av_alpha_min);
    m.set("av_alpha_max", cfg_.av_alpha_max);
    m.set("av_decay", cfg_.av_decay);
  }
  if (cfg_.ac_type != ACType::None) m.set("ac_type", ac_type_name(cfg_.ac_type));
  if (cfg_.isothermal) m.set("eos_type", "isothermal");
  if (cfg_.ambient_pressure > 0) m.set("eos_ambient_pressure", cfg_.ambient_pressure);
  if (cfg_.gradient != GradientType::Kernel) {
    m.set("sph_gradient", gradient_name(cfg_.gradient));
    m.set("sph_gradient_isotropy", cfg_.gradient_isotropy);
  }
  if (r_.body) {
    m.set("gravity", gravity_module(cfg_.gravity).name);
    gravity_module(cfg_.gravity).summary(cfg_, m);
  }
}

/// summary.json's "integrator": what the time integration cost (steps, evaluations, rejections,
/// nonlinear and linear iterations, tolerances); the TS type or SUNDIALS method also into "method".
template <int D> PetscErrorCode RunSummary<D>::summary_integrator(Json &it, Json &m, double wall) const {
  PetscFunctionBeginUser;
  it.set("name", integrator_name(cfg_.integrator));
  it.set("steps", r_.step);
  it.set("rhs_evaluations", r_.rhs_evals);
  it.set("rhs_per_step", r_.step > 0 ? static_cast<double>(r_.rhs_evals) / r_.step : 0.0);
  PetscCall(r_.stepper->summary(it, m)); // the method, its counters and tolerances
  {
    Json sc = Json::object();
    sc.set("length", r_.tol_scale[0]);
    sc.set("speed", r_.tol_scale[1]);
    sc.set("energy", r_.tol_scale[2]);
    it.set("atol_scales", sc);
  }
  it.set("wall_seconds", wall);
  it.set("rhs_seconds", r_.time_rhs);
  if (r_.fire) {
    Json f = Json::object();
    f.set("rms_acceleration", r_.fire_a_rms);
    f.set("converged", r_.relaxed);
    f.set("stops", r_.fire->stops());
    it.set("fire", f);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// summary.json's "conservation": energy, momentum and angular momentum against the initial state.
template <int D> void RunSummary<D>::summary_conservation(Json &c, const Totals &fin) const {
  const double e0 = r_.initial.energy();
  c.set("energy_initial", e0);
  c.set("energy_final", fin.energy());
  c.set("energy_rel_drift", std::fabs(fin.energy() - e0) / std::fabs(e0));
  c.set("energy_rel_drift_max", r_.max_energy_drift);
  double dp = 0, pabs = 0;
  for (int a = 0; a < 3; ++a) dp += (fin.momentum[a] - r_.initial.momentum[a]) * (fin.momentum[a] - r_.initial.momentum[a]);
  c.set("momentum_abs_drift", std::sqrt(dp));
  {
    double dL = 0, L0 = 0;
    for (int a = 0; a < 3; ++a) {
      dL += (fin.L[a] - r_.initial.L[a]) * (fin.L[a] - r_.initial.L[a]);
      L0 += r_.initial.L[a] * r_.initial.L[a];
    }
    c.set("angular_momentum_initial", std::sqrt(L0));
    c.set("angular_momentum_abs_drift", std::sqrt(dL));
    c.set("angular_momentum_rel_drift", L0 > 0 ? std::sqrt(dL / L0) : std::sqrt(dL));
  }
  for (int a = 0; a < D; ++a) pabs += fin.momentum[a] * fin.momentum[a];
  c.set("momentum_final", std::sqrt(pabs));
  c.set("mass", fin.mass);
}

/// Writes the summary atomically (a temporary name, then rename), on rank 0.
template <int D> PetscErrorCode RunSummary<D>::write_json_file(const std::string &path, const Json &j) const {
  PetscFunctionBeginUser;
  std::ofstream out(path + ".tmp");
  out << j.dump();
  out.close();
  PetscCheck(out.good() && std::rename((path + ".tmp").c_str(), path.c_str()) == 0, PETSC_COMM_SELF,
             PETSC_ERR_FILE_WRITE, "cannot write %s", path.c_str());
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// The run's last line but two: time per phase (rank 0's clocks; the RHS includes its halo exchanges).
template <int D> PetscErrorCode RunSummary<D>::print_phase_times(double wall) const {
  PetscFunctionBeginUser;
  // Time per phase (rank 0's clocks; the RHS includes its halo exchanges and reductions).
  const double other = wall - r_.wall_setup - r_.time_rhs - r_.time_rebuild - r_.time_output;
  auto pc = [&](double x) { return wall > 0 ? 100.0 * x / wall : 0.0; };
  PetscCall(PetscPrintf(PETSC_COMM_SELF,
                        "time per phase: setup %.3f s (%.1f%%), RHS %.3f s (%.1f%%, %lld evaluations), rebuild "
                        "%.3f s (%.1f%%, %d migrations %.3f s), output %.3f s (%.1f%%, %.3g MB), integrator and "
                        "rest %.3f s (%.1f%%); total %.3f s\n",
                        r_.wall_setup, pc(r_.wall_setup), r_.time_rhs, pc(r_.time_rhs), r_.rhs_evals - r_.rhs0, r_.time_rebuild,
                        pc(r_.time_rebuild), r_.migrations, r_.time_migrate, r_.time_output, pc(r_.time_output),
                        r_.bytes_output / 1e6, other, pc(other), wall));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template class RunSummary<1>;
template class RunSummary<2>;
template class RunSummary<3>;

} // namespace run_detail
} // namespace sph
