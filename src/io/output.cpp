// Snapshots (HDF5 + XDMF) and the time series.
#include "run/simulation_impl.hpp"

namespace sph {
namespace run_detail {

template <int D> PetscErrorCode Simulation<D>::write_output(Output kind) {
  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(log_events().output, 0, 0, 0, 0));
  const double t0 = MPI_Wtime();
  const bool regular = kind == Output::Initial || kind == Output::Regular || kind == Output::Final;
  const bool consistent = kind == Output::Regular || kind == Output::Final || kind == Output::Checkpoint;
  PetscCall(unpack());
  // The run's own state before the output evaluation: every swarm field, the kdk cache, the
  // bounds the next step takes and the scalars of the loop. Restart data come from here.
  std::vector<std::vector<double>> saved;
  PetscCall(copy_fields(&saved, false));
  const typename Hydro<D>::Memo memo = hydro_.memo();
  const double dt_body = dt_body_, t_last = t_last_eval_, t_prev = t_prev_eval_;
  const long long rhs_evals = rhs_evals_;
  const double rhs_seconds = time_rhs_;
  std::vector<double> kdk_rhs;
  PetscCall(kdk_cache(&kdk_rhs));
  if (consistent) PetscCall(evaluate(U_, F_, t_)); // derived fields of the state written

  SnapshotHeader h;
  PetscCall(snapshot_header(regular, memo.stats, memo.r_cut, {dt_body, t_last, t_prev}, rhs_evals,
                            !kdk_rhs.empty(), &h));
  const double gk = kernel_info(cfg_.kernel).gamma_K[D - 1];
  std::vector<double> hsm(n_);
  double *x, *v, *m, *u, *H, *rho, *P, *c, *ngb;
  const double *acc;
  std::int64_t *id;
  PetscCall(parts_.get(field::neighbours, &ngb));
  PetscCall(parts_.get(field::coordinates, &x));
  PetscCall(parts_.get(field::velocity, &v));
  PetscCall(parts_.get(field::mass, &m));
  PetscCall(parts_.get(field::u, &u));
  PetscCall(parts_.get(field::H, &H));
  PetscCall(parts_.get(field::rho, &rho));
  PetscCall(parts_.get(field::pressure, &P));
  PetscCall(parts_.get(field::sound_speed, &c));
  PetscCall(VecGetArrayRead(F_, &acc)); // the accelerations of the evaluation at this state
  PetscCall(parts_.get_ids(&id));
  for (int i = 0; i < n_; ++i) hsm[i] = H[i] / gk;
  std::vector<SnapshotField> fields = {{"Coordinates", D, x, true},
                                       {"Velocities", D, v, true},
                                       {"Masses", 1, m, false},
                                       {"InternalEnergy", 1, u, false},
                                       {"Density", 1, rho, false},
                                       {"SmoothingLength", 1, hsm.data(), false},
                                       {"KernelSupportRadius", 1, H, false},
                                       {"Pressure", 1, P, false},
                                       {"SoundSpeed", 1, c, false},
                                       {"Accelerations", D, acc + D * n_, true},
                                       {"NumberOfNeighbours", 1, ngb, false}};
  // Module fields under SWIFT's names where SWIFT has them.
  std::vector<std::pair<const char *, double *>> mod;
  if (cfg_.ii) { // Velocities is the fluid velocity u in both forms; ParticleVelocities is V
    double *p;
    PetscCall(parts_.get(field::ii_velocity, &p));
    mod.push_back({field::ii_velocity, p});
    if (cfg_.ii_mass_matrix) {
      fields[1].data = p;
      fields.push_back({"ParticleVelocities", D, v, true});
    } else {
      fields.push_back({"ParticleVelocities", D, p, true});
    }
  }
  const SwitchModule &sw = switch_module(cfg_.av_switch);
  std::vector<std::pair<const char *, const char *>> module_out = {{field::alpha, "ViscosityParameters"},
                                                                   {field::alpha_diff, "DiffusionParameters"},
                                                                   {field::energy_density, "EnergyDensity"}};
  for (const SwitchModule::Field &f : sw.fields)
    if (f.snapshot) module_out.push_back({f.name, f.snapshot});
  for (const auto &nf : module_out)
    if (parts_.has(nf.first)) {
      double *p;
      PetscCall(parts_.get(nf.first, &p));
      mod.push_back({nf.first, p});
      fields.push_back({nf.second, 1, p, false});
    }
  restart_fields(saved, kdk_rhs, &fields);
  char name[64];
  if (kind == Output::Failure)
    std::snprintf(name, sizeof name, "/failure.h5");
  else if (kind == Output::Checkpoint)
    std::snprintf(name, sizeof name, "/checkpoint_step%08lld.h5", step_);
  else
    std::snprintf(name, sizeof name, "/snapshot_%04d.h5", snapshot_index_);
  double bytes = 0;
  SnapshotFormat format;
  format.single = cfg_.output_single;
  format.compression = cfg_.output_compression;
  PetscErrorCode ierr = write_snapshot(comm_, cfg_.output_dir + name, h, n_, fields, id, format, &bytes);
  for (auto &mf : mod) PetscCall(parts_.restore(mf.first, &mf.second));
  PetscCall(parts_.restore_ids(&id));
  PetscCall(VecRestoreArrayRead(F_, &acc));
  PetscCall(parts_.restore(field::sound_speed, &c));
  PetscCall(parts_.restore(field::pressure, &P));
  PetscCall(parts_.restore(field::rho, &rho));
  PetscCall(parts_.restore(field::H, &H));
  PetscCall(parts_.restore(field::u, &u));
  PetscCall(parts_.restore(field::neighbours, &ngb));
  PetscCall(parts_.restore(field::mass, &m));
  PetscCall(parts_.restore(field::velocity, &v));
  PetscCall(parts_.restore(field::coordinates, &x));
  PetscCall(ierr);
  if (consistent && kind != Output::Final) { // undo the output evaluation: the run goes on unchanged
    PetscCall(copy_fields(&saved, true));
    hydro_.recall(memo);
    dt_body_ = dt_body, t_last_eval_ = t_last, t_prev_eval_ = t_prev;
  }
  rhs_evals_ = rhs_evals, time_rhs_ = rhs_seconds; // output evaluations are not the integrator's cost
  if (regular) {
    ++snapshot_index_;
    if (rank_ == 0) PetscCall(write_series_xdmf(cfg_.output_dir, snapshot_index_));
  }
  if (kind == Output::Checkpoint) rotate_checkpoints(cfg_.output_dir + name);
  bytes_output_ += bytes;
  time_output_ += MPI_Wtime() - t0;
  output_wall_max_ = std::max(output_wall_max_, MPI_Wtime() - t0);
  PetscCall(PetscLogEventEnd(log_events().output, 0, 0, 0, 0));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Copies every swarm field into *saved (back = false) or back from it (back = true): the run's own
/// state around an output evaluation, and the restart data.
template <int D>
PetscErrorCode Simulation<D>::copy_fields(std::vector<std::vector<double>> *saved, bool back) {
  PetscFunctionBeginUser;
  if (!back) saved->resize(parts_.real_fields.size());
  for (size_t k = 0; k < saved->size(); ++k) {
    double *p;
    PetscCall(parts_.get(parts_.real_fields[k].first.c_str(), &p));
    std::vector<double> &sv = (*saved)[k];
    if (back)
      std::copy(sv.begin(), sv.end(), p);
    else
      sv.assign(p, p + static_cast<size_t>(n_) * parts_.real_fields[k].second);
    PetscCall(parts_.restore(parts_.real_fields[k].first.c_str(), &p));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// kdk's cached derivative (velocity, u and state-block rates per particle), empty when it has none.
template <int D> PetscErrorCode Simulation<D>::kdk_cache(std::vector<double> *kdk_rhs) {
  PetscFunctionBeginUser;
  Vec Fc = nullptr;
  PetscBool valid = PETSC_FALSE;
  if (ts()) PetscCall(TSKDKGetCachedRHS(ts(), &Fc, &valid));
  if (valid) {
    const int ns = static_cast<int>(state_fields_.size());
    const double *f;
    const int nc = D + 1 + ns;
    kdk_rhs->resize(static_cast<size_t>(n_) * nc);
    PetscCall(VecGetArrayRead(Fc, &f));
    for (int i = 0; i < n_; ++i) {
      double *r = &(*kdk_rhs)[static_cast<size_t>(nc) * i];
      for (int a = 0; a < D; ++a) r[a] = f[D * n_ + D * i + a];
      r[D] = f[2 * D * n_ + i];
      for (int k = 0; k < ns; ++k) r[D + 1 + k] = f[block(k) + i];
    }
    PetscCall(VecRestoreArrayRead(Fc, &f));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// The snapshot's header: the scene, options and the run state a restart continues from.
template <int D>
PetscErrorCode Simulation<D>::snapshot_header(bool regular, const HydroStats &ms, double r_cut, EvalTimes ev,
                                              long long rhs_evals, bool kdk_valid, SnapshotHeader *h) {
  PetscFunctionBeginUser;
  h->time = t_;
  h->dt = dt_;
  h->step = step_;
  h->dim = D;
  for (int a = 0; a < 3; ++a) h->box[a] = box_.length[a], h->origin[a] = box_.lo[a];
  for (int k = 0; k < 3; ++k) h->units_cgs[k] = cfg_.units_cgs[k];
  h->periodic = true;
  for (int a = 0; a < D; ++a) h->periodic = h->periodic && box_.periodic(a);
  h->scene = cfg_.scene;
  h->parameters = cfg_.as_pairs();
  h->runtime_pars = options_as_pairs();
  h->state = {{"Ranks", static_cast<double>(size_)},
              {"SnapshotNext", static_cast<double>(snapshot_index_ + (regular ? 1 : 0))},
              {"CellHint", cell_hint_},
              {"LastEvaluation", ev.t_last},
              {"PreviousEvaluation", ev.t_prev},
              {"DtBody", ev.dt_body},
              {"DtCFL", ms.dt_cfl},
              {"DtEnergy", ms.dt_energy},
              {"DtForce", ms.dt_force},
              {"RCut", r_cut},
              {"HMax", ms.H_max},
              {"NeighboursMean", ms.neighbours_mean},
              {"NeighboursMin", ms.neighbours_min},
              {"NeighboursMax", ms.neighbours_max},
              {"KDKCacheValid", kdk_valid ? 1.0 : 0.0},
              {"RHSEvaluations", static_cast<double>(rhs_evals)},
              {"FixedParticles", static_cast<double>(n_fixed_)},
              {"ImbalanceMax", imbalance_max_}};
  for (const RestartScalar &v : restart_scalars()) h->state.push_back({v.key, *v.value});
  for (const auto &kv : scene_.history()) h->state.push_back({"Scene" + kv.first, kv.second});
  {
    std::vector<long long> counts(size_);
    long long mine = n_;
    PetscCallMPI(MPI_Allgather(&mine, 1, MPI_LONG_LONG, counts.data(), 1, MPI_LONG_LONG, comm_));
    h->int_state.push_back({"RankCounts", counts});
    h->int_state.push_back({"ProcessGrid", {dom_.procs[0], dom_.procs[1], dom_.procs[2]}});
    h->int_state.push_back({"Cells", {dom_.cells[0], dom_.cells[1], dom_.cells[2]}});
    for (int a = 0; a < 3; ++a)
      h->int_state.push_back({std::string("Ownership") + "XYZ"[a],
                              std::vector<long long>(dom_.ownership[a].begin(), dom_.ownership[a].end())});
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// The restart data (/RestartState/Particles, double precision) from the state saved before the
/// output evaluation, and kdk's cache.
template <int D>
void Simulation<D>::restart_fields(const std::vector<std::vector<double>> &saved,
                                   const std::vector<double> &kdk_rhs, std::vector<SnapshotField> *fields) {
  auto saved_of = [&](const char *name) -> const std::vector<double> * {
    for (size_t k = 0; k < saved.size(); ++k)
      if (parts_.real_fields[k].first == name) return &saved[k];
    return nullptr;
  };
  const SwitchModule &sw = switch_module(cfg_.av_switch);
  const int ns = static_cast<int>(state_fields_.size());
  // the support radii the next density pass starts from, the divergences its prediction uses, the
  // module state
  std::vector<const char *> restart_names = {field::H, field::div_v, field::div_v_prev};
  if (n_fixed_ > 0) restart_names.push_back(field::fixed);
  if (cfg_.ii && cfg_.ii_lambda_local) // the first solve's lambda_i after the restart
    for (const char *f : {field::curl_v, field::sound_speed}) restart_names.push_back(f);
  for (const SwitchModule::Field &f : sw.fields) // the switch's state, then alpha and the other modules'
    if (f.restart) restart_names.push_back(f.name);
  for (const char *f : {field::alpha, field::alpha_diff, field::ii_velocity})
    if (parts_.has(f)) restart_names.push_back(f);
  if (cfg_.output_single)
    for (const char *f : {field::coordinates, field::velocity, field::mass, field::u})
      restart_names.push_back(f);
  for (const char *f : restart_names) {
    const std::vector<double> *sv = saved_of(f);
    int bs = 1;
    for (const auto &rf : parts_.real_fields)
      if (rf.first == f) bs = rf.second;
    SnapshotField sf{f, bs, sv->data(), false};
    sf.restart = true;
    fields->push_back(sf);
  }
  if (!kdk_rhs.empty()) {
    SnapshotField sf{"kdk_rhs", D + 1 + ns, kdk_rhs.data(), false};
    sf.restart = true;
    fields->push_back(sf);
  }
}

/// Keeps the two newest wall-clock checkpoints.
template <int D> void Simulation<D>::rotate_checkpoints(const std::string &path) {
  checkpoints_.push_back(path);
  if (checkpoints_.size() > 2) {
    if (rank_ == 0) {
      const std::string old = checkpoints_.front();
      std::remove(old.c_str());
      std::remove((old.substr(0, old.size() - 3) + ".xmf").c_str());
    }
    checkpoints_.erase(checkpoints_.begin());
  }
}

/// One row of output_dir/timeseries.csv: conserved totals, alpha statistics and the scene's columns.
template <int D> PetscErrorCode Simulation<D>::write_timeseries() {
  PetscFunctionBeginUser;
  Totals now;
  PetscCall(totals(&now));
  SeriesRow row = {{"time", t_},
                   {"step", static_cast<double>(step_)},
                   {"kinetic", now.kinetic},
                   {"thermal", now.thermal},
                   {"potential", now.potential},
                   {"energy", now.energy()},
                   {"energy_rel_drift", (now.energy() - initial_.energy()) / std::fabs(initial_.energy())}};
  for (int a = 0; a < D; ++a) row.push_back({std::string("momentum_") + "xyz"[a], now.momentum[a]});
  if (D == 2) row.push_back({"angular_momentum", now.L[2]});
  if (D == 3)
    for (int a = 0; a < 3; ++a) row.push_back({std::string("angular_momentum_") + "xyz"[a], now.L[a]});
  PetscCall(with_view([&](const ParticleView &p) -> PetscErrorCode {
    PetscFunctionBeginUser;
    if (p.alpha) {
      // alpha, and the coefficient that acts in the viscosity: alpha times the Balsara factor
      // for the switches that apply it (SPHENIX), alpha itself for the others.
      const bool balsara = switch_module(cfg_.av_switch).balsara;
      double *bal = nullptr;
      if (balsara) PetscCall(parts_.get(field::balsara, &bal));
      double loc[3] = {0, 0, 0}, glob[3], mx = 0, gmx;
      for (int i = 0; i < p.n; ++i) {
        if (p.fixed[i] != 0) continue;
        loc[0] += p.alpha[i], loc[1] += 1, mx = std::max(mx, p.alpha[i]);
        loc[2] += p.alpha[i] * (bal ? bal[i] : 1.0);
      }
      if (bal) PetscCall(parts_.restore(field::balsara, &bal));
      PetscCallMPI(MPI_Allreduce(loc, glob, 3, MPI_DOUBLE, MPI_SUM, comm_));
      PetscCallMPI(MPI_Allreduce(&mx, &gmx, 1, MPI_DOUBLE, MPI_MAX, comm_));
      row.push_back({"alpha_mean", glob[1] > 0 ? glob[0] / glob[1] : 0.0});
      row.push_back({"alpha_max", gmx});
      row.push_back({"alpha_effective_mean", glob[1] > 0 ? glob[2] / glob[1] : 0.0});
    }
    if (cfg_.ambient_pressure > 0) { // negative effective pressure P - P_b: tensile instability
      double loc[2] = {0, 0}, glob[2];
      for (int i = 0; i < p.n; ++i)
        if (p.fixed[i] == 0) loc[0] += p.P[i] < cfg_.ambient_pressure, loc[1] += 1;
      PetscCallMPI(MPI_Allreduce(loc, glob, 2, MPI_DOUBLE, MPI_SUM, comm_));
      const double frac = glob[1] > 0 ? glob[0] / glob[1] : 0.0;
      row.push_back({"ambient_tension_fraction", frac});
      if (frac > 0 && ambient_tension_time_ < 0) {
        ambient_tension_time_ = t_;
        PetscCall(PetscPrintf(
            comm_,
            "warning: -eos_ambient_pressure %g exceeds the pressure of %.3g%% of the particles at t = %g: "
            "P - P_b < 0 there (SPH tensile instability)\n",
            cfg_.ambient_pressure, 100 * frac, t_));
      }
      ambient_tension_max_ = std::max(ambient_tension_max_, frac);
    }
    PetscCall(scene_.timeseries(comm_, cfg_, box_, p, t_, row));
    PetscFunctionReturn(PETSC_SUCCESS);
  }));
  if (rank_ == 0) {
    const std::string path = cfg_.output_dir + "/timeseries.csv";
    std::ofstream out(path, series_header_ ? std::ios::app : std::ios::trunc);
    if (!series_header_) {
      for (size_t k = 0; k < row.size(); ++k) out << (k ? "," : "") << row[k].first;
      out << "\n";
      series_header_ = true;
    }
    char buf[32];
    for (size_t k = 0; k < row.size(); ++k) {
      std::snprintf(buf, sizeof buf, "%.12g", row[k].second);
      out << (k ? "," : "") << buf;
    }
    out << "\n";
    PetscCheck(out.good(), PETSC_COMM_SELF, PETSC_ERR_FILE_WRITE, "cannot write %s", path.c_str());
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

template class Simulation<1>;
template class Simulation<2>;
template class Simulation<3>;

} // namespace run_detail
} // namespace sph
