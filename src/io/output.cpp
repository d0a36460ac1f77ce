// Snapshots (HDF5 + XDMF) and the time series.
#include "run/simulation_impl.hpp"

namespace sph {
namespace run_detail {

template <int D> PetscErrorCode RunOutput<D>::write_output(Output kind) {
  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(log_events().output, 0, 0, 0, 0));
  const double t0 = MPI_Wtime();
  const bool regular = kind == Output::Initial || kind == Output::Regular || kind == Output::Final;
  const bool consistent = kind == Output::Regular || kind == Output::Final || kind == Output::Checkpoint;
  PetscCall(r_.setup->unpack());
  // The run's own state before the output evaluation: every swarm field, the kdk cache, the
  // bounds the next step takes and the scalars of the loop. Restart data come from here.
  std::vector<std::vector<double>> saved;
  PetscCall(copy_fields(&saved, false));
  const typename Hydro<D>::Memo memo = r_.hydro.memo();
  const double dt_body = r_.dt_body, t_last = r_.t_last_eval, t_prev = r_.t_prev_eval;
  const long long rhs_evals = r_.rhs_evals;
  const double rhs_seconds = r_.time_rhs;
  std::vector<double> kdk_rhs;
  PetscCall(kdk_cache(&kdk_rhs));
  if (consistent) PetscCall(r_.rhs->evaluate(r_.U, r_.F, r_.t)); // derived fields of the state written

  SnapshotHeader h;
  r_.block_mid_cycle = r_.stepper && !r_.stepper->synchronised() ? 1.0 : 0.0;
  PetscCall(snapshot_header(regular, memo.stats, memo.r_cut, {dt_body, t_last, t_prev}, rhs_evals,
                            !kdk_rhs.empty(), &h));
  const double gk = kernel_info(cfg_.kernel).gamma_K[D - 1];
  std::vector<double> hsm(r_.n);
  double *x, *v, *m, *u, *H, *rho, *P, *c, *ngb;
  const double *acc;
  std::int64_t *id;
  PetscCall(r_.parts.get(field::neighbours, &ngb));
  PetscCall(r_.parts.get(field::coordinates, &x));
  PetscCall(r_.parts.get(field::velocity, &v));
  PetscCall(r_.parts.get(field::mass, &m));
  PetscCall(r_.parts.get(field::u, &u));
  PetscCall(r_.parts.get(field::H, &H));
  PetscCall(r_.parts.get(field::rho, &rho));
  PetscCall(r_.parts.get(field::pressure, &P));
  PetscCall(r_.parts.get(field::sound_speed, &c));
  PetscCall(VecGetArrayRead(r_.F, &acc)); // the accelerations of the evaluation at this state
  PetscCall(r_.parts.get_ids(&id));
  for (int i = 0; i < r_.n; ++i) hsm[i] = H[i] / gk;
  std::vector<SnapshotField> fields = {{"Coordinates", D, x, true},
                                       {"Velocities", D, v, true},
                                       {"Masses", 1, m, false},
                                       {"InternalEnergy", 1, u, false},
                                       {"Density", 1, rho, false},
                                       {"SmoothingLength", 1, hsm.data(), false},
                                       {"KernelSupportRadius", 1, H, false},
                                       {"Pressure", 1, P, false},
                                       {"SoundSpeed", 1, c, false},
                                       {"Accelerations", D, acc + D * r_.n, true},
                                       {"NumberOfNeighbours", 1, ngb, false}};
  // Module fields under SWIFT's names where SWIFT has them.
  std::vector<std::pair<const char *, double *>> mod;
  if (cfg_.ii) { // Velocities is the fluid velocity u in both forms; ParticleVelocities is V
    double *p;
    PetscCall(r_.parts.get(field::ii_velocity, &p));
    mod.push_back({field::ii_velocity, p});
    if (cfg_.ii_mass_matrix) {
      fields[1].data = p;
      fields.push_back({"ParticleVelocities", D, v, true});
    } else {
      fields.push_back({"ParticleVelocities", D, p, true});
    }
  }
  std::vector<std::pair<const char *, const char *>> module_out = {{field::alpha, "ViscosityParameters"}};
  for (const SwitchModule::Field &f : module_fields(cfg_))
    if (f.snapshot) module_out.push_back({f.name, f.snapshot});
  for (const auto &nf : module_out)
    if (r_.parts.has(nf.first)) {
      double *p;
      PetscCall(r_.parts.get(nf.first, &p));
      mod.push_back({nf.first, p});
      fields.push_back({nf.second, 1, p, false});
    }
  restart_fields(saved, kdk_rhs, &fields);
  char name[64];
  if (kind == Output::Failure)
    std::snprintf(name, sizeof name, "/failure.h5");
  else if (kind == Output::Checkpoint)
    std::snprintf(name, sizeof name, "/checkpoint_step%08lld.h5", r_.step);
  else
    std::snprintf(name, sizeof name, "/snapshot_%04d.h5", r_.snapshot_index);
  double bytes = 0;
  SnapshotFormat format;
  format.single = cfg_.output_single;
  format.compression = cfg_.output_compression;
  PetscErrorCode ierr = write_snapshot(comm_, cfg_.output_dir + name, h, r_.n, fields, id, format, &bytes);
  for (auto &mf : mod) PetscCall(r_.parts.restore(mf.first, &mf.second));
  PetscCall(r_.parts.restore_ids(&id));
  PetscCall(VecRestoreArrayRead(r_.F, &acc));
  PetscCall(r_.parts.restore(field::sound_speed, &c));
  PetscCall(r_.parts.restore(field::pressure, &P));
  PetscCall(r_.parts.restore(field::rho, &rho));
  PetscCall(r_.parts.restore(field::H, &H));
  PetscCall(r_.parts.restore(field::u, &u));
  PetscCall(r_.parts.restore(field::neighbours, &ngb));
  PetscCall(r_.parts.restore(field::mass, &m));
  PetscCall(r_.parts.restore(field::velocity, &v));
  PetscCall(r_.parts.restore(field::coordinates, &x));
  PetscCall(ierr);
  if (consistent && kind != Output::Final) { // undo the output evaluation: the run goes on unchanged
    PetscCall(copy_fields(&saved, true));
    r_.hydro.recall(memo);
    r_.dt_body = dt_body, r_.t_last_eval = t_last, r_.t_prev_eval = t_prev;
  }
  r_.rhs_evals = rhs_evals, r_.time_rhs = rhs_seconds; // output evaluations are not the integrator's cost
  if (regular) {
    ++r_.snapshot_index;
    if (rank_ == 0) PetscCall(write_series_xdmf(cfg_.output_dir, r_.snapshot_index));
  }
  if (kind == Output::Checkpoint) rotate_checkpoints(cfg_.output_dir + name);
  r_.bytes_output += bytes;
  r_.time_output += MPI_Wtime() - t0;
  r_.output_wall_max = std::max(r_.output_wall_max, MPI_Wtime() - t0);
  PetscCall(PetscLogEventEnd(log_events().output, 0, 0, 0, 0));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Copies every swarm field into *saved (back = false) or back from it (back = true): the run's own
/// state around an output evaluation, and the restart data.
template <int D>
PetscErrorCode RunOutput<D>::copy_fields(std::vector<std::vector<double>> *saved, bool back) {
  PetscFunctionBeginUser;
  if (!back) saved->resize(r_.parts.real_fields.size());
  for (size_t k = 0; k < saved->size(); ++k) {
    double *p;
    PetscCall(r_.parts.get(r_.parts.real_fields[k].first.c_str(), &p));
    std::vector<double> &sv = (*saved)[k];
    if (back)
      std::copy(sv.begin(), sv.end(), p);
    else
      sv.assign(p, p + static_cast<size_t>(r_.n) * r_.parts.real_fields[k].second);
    PetscCall(r_.parts.restore(r_.parts.real_fields[k].first.c_str(), &p));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// kdk's cached derivative (velocity, u and state-block rates per particle), empty when it has none.
template <int D> PetscErrorCode RunOutput<D>::kdk_cache(std::vector<double> *kdk_rhs) {
  PetscFunctionBeginUser;
  Vec Fc = nullptr;
  PetscBool valid = PETSC_FALSE;
  if (r_.ts()) PetscCall(TSKDKGetCachedRHS(r_.ts(), &Fc, &valid));
  if (valid) {
    const int ns = static_cast<int>(r_.state_fields.size());
    const double *f;
    const int nc = D + 1 + ns;
    kdk_rhs->resize(static_cast<size_t>(r_.n) * nc);
    PetscCall(VecGetArrayRead(Fc, &f));
    for (int i = 0; i < r_.n; ++i) {
      double *r = &(*kdk_rhs)[static_cast<size_t>(nc) * i];
      for (int a = 0; a < D; ++a) r[a] = f[D * r_.n + D * i + a];
      r[D] = f[2 * D * r_.n + i];
      for (int k = 0; k < ns; ++k) r[D + 1 + k] = f[r_.block(k) + i];
    }
    PetscCall(VecRestoreArrayRead(Fc, &f));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// The snapshot's header: the scene, options and the run state a restart continues from.
template <int D>
PetscErrorCode RunOutput<D>::snapshot_header(bool regular, const HydroStats &ms, double r_cut, EvalTimes ev,
                                              long long rhs_evals, bool kdk_valid, SnapshotHeader *h) {
  PetscFunctionBeginUser;
  h->time = r_.t;
  h->dt = r_.dt;
  h->step = r_.step;
  h->dim = D;
  for (int a = 0; a < 3; ++a) h->box[a] = r_.box.length[a], h->origin[a] = r_.box.lo[a];
  for (int k = 0; k < 3; ++k) h->units_cgs[k] = cfg_.units_cgs[k];
  h->periodic = true;
  for (int a = 0; a < D; ++a) h->periodic = h->periodic && r_.box.periodic(a);
  h->scene = cfg_.scene;
  h->parameters = cfg_.as_pairs();
  h->runtime_pars = options_as_pairs();
  h->state = {{"Ranks", static_cast<double>(size_)},
              {"SnapshotNext", static_cast<double>(r_.snapshot_index + (regular ? 1 : 0))},
              {"CellHint", r_.cell_hint},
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
              {"FixedParticles", static_cast<double>(r_.n_fixed)},
              {"ImbalanceMax", r_.imbalance_max}};
  for (const RestartScalar &v : r_.restart->restart_scalars()) h->state.push_back({v.key, *v.value});
  for (const auto &kv : scene_.history()) h->state.push_back({"Scene" + kv.first, kv.second});
  {
    std::vector<long long> counts(size_);
    long long mine = r_.n;
    PetscCallMPI(MPI_Allgather(&mine, 1, MPI_LONG_LONG, counts.data(), 1, MPI_LONG_LONG, comm_));
    h->int_state.push_back({"RankCounts", counts});
    h->int_state.push_back({"ProcessGrid", {r_.dom.procs[0], r_.dom.procs[1], r_.dom.procs[2]}});
    h->int_state.push_back({"Cells", {r_.dom.cells[0], r_.dom.cells[1], r_.dom.cells[2]}});
    for (int a = 0; a < 3; ++a)
      h->int_state.push_back({std::string("Ownership") + "XYZ"[a],
                              std::vector<long long>(r_.dom.ownership[a].begin(), r_.dom.ownership[a].end())});
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// The restart data (/RestartState/Particles, double precision) from the state saved before the
/// output evaluation, and kdk's cache.
template <int D>
void RunOutput<D>::restart_fields(const std::vector<std::vector<double>> &saved,
                                   const std::vector<double> &kdk_rhs, std::vector<SnapshotField> *fields) {
  auto saved_of = [&](const char *name) -> const std::vector<double> * {
    for (size_t k = 0; k < saved.size(); ++k)
      if (r_.parts.real_fields[k].first == name) return &saved[k];
    return nullptr;
  };
  const int ns = static_cast<int>(r_.state_fields.size());
  // the support radii the next density pass starts from, the divergences its prediction uses, the
  // module state
  std::vector<const char *> restart_names = {field::H, field::div_v, field::div_v_prev};
  if (r_.n_fixed > 0) restart_names.push_back(field::fixed);
  if (cfg_.ii && cfg_.ii_lambda_local) // the first solve's lambda_i after the restart
    for (const char *f : {field::curl_v, field::sound_speed}) restart_names.push_back(f);
  if (r_.parts.has(field::alpha)) restart_names.push_back(field::alpha);
  for (const SwitchModule::Field &f : module_fields(cfg_)) // the modules' state
    if (f.restart) restart_names.push_back(f.name);
  if (r_.parts.has(field::ii_velocity)) restart_names.push_back(field::ii_velocity);
  if (cfg_.block_steps) { // kdk_block: the allowed steps, and what a particle inactive after the restart reads
    for (const char *f : {field::dt_block, field::rho, field::gradh, field::curl_v, field::neighbours})
      restart_names.push_back(f);
    if (r_.parts.has(field::energy_density)) restart_names.push_back(field::energy_density);
  }
  if (cfg_.output_single)
    for (const char *f : {field::coordinates, field::velocity, field::mass, field::u})
      restart_names.push_back(f);
  for (const char *f : restart_names) {
    const std::vector<double> *sv = saved_of(f);
    int bs = 1;
    for (const auto &rf : r_.parts.real_fields)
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
template <int D> void RunOutput<D>::rotate_checkpoints(const std::string &path) {
  r_.checkpoints.push_back(path);
  if (r_.checkpoints.size() > 2) {
    if (rank_ == 0) {
      const std::string old = r_.checkpoints.front();
      std::remove(old.c_str());
      std::remove((old.substr(0, old.size() - 3) + ".xmf").c_str());
    }
    r_.checkpoints.erase(r_.checkpoints.begin());
  }
}

/// One row of output_dir/timeseries.csv: conserved totals, alpha statistics and the scene's columns.
template <int D> PetscErrorCode RunOutput<D>::write_timeseries() {
  PetscFunctionBeginUser;
  Totals now;
  PetscCall(r_.rhs->totals(&now));
  SeriesRow row = {{"time", r_.t},
                   {"step", static_cast<double>(r_.step)},
                   {"kinetic", now.kinetic},
                   {"thermal", now.thermal},
                   {"potential", now.potential},
                   {"energy", now.energy()},
                   {"energy_rel_drift", (now.energy() - r_.initial.energy()) / std::fabs(r_.initial.energy())}};
  for (int a = 0; a < D; ++a) row.push_back({std::string("momentum_") + "xyz"[a], now.momentum[a]});
  row.push_back({"disorder_e0", r_.disorder_e0});
  if (D == 2) row.push_back({"angular_momentum", now.L[2]});
  if (D == 3)
    for (int a = 0; a < 3; ++a) row.push_back({std::string("angular_momentum_") + "xyz"[a], now.L[a]});
  PetscCall(r_.with_view([&](const ParticleView &p) -> PetscErrorCode {
    PetscFunctionBeginUser;
    if (p.alpha) {
      // alpha, and the coefficient that acts in the viscosity: alpha times the Balsara factor
      // for the switches that apply it (SPHENIX), alpha itself for the others.
      const bool balsara = switch_module(cfg_.av_switch).balsara;
      double *bal = nullptr;
      if (balsara) PetscCall(r_.parts.get(field::balsara, &bal));
      double loc[3] = {0, 0, 0}, glob[3], mx = 0, gmx;
      for (int i = 0; i < p.n; ++i) {
        if (p.fixed[i] != 0) continue;
        loc[0] += p.alpha[i], loc[1] += 1, mx = std::max(mx, p.alpha[i]);
        loc[2] += p.alpha[i] * (bal ? bal[i] : 1.0);
      }
      if (bal) PetscCall(r_.parts.restore(field::balsara, &bal));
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
      if (frac > 0 && r_.ambient_tension_time < 0) {
        r_.ambient_tension_time = r_.t;
        PetscCall(PetscPrintf(
            comm_,
            "warning: -eos_ambient_pressure %g exceeds the pressure of %.3g%% of the particles at t = %g: "
            "P - P_b < 0 there (SPH tensile instability)\n",
            cfg_.ambient_pressure, 100 * frac, r_.t));
      }
      r_.ambient_tension_max = std::max(r_.ambient_tension_max, frac);
    }
    { // the neighbour count's relative scatter over the fluid (0 on a lattice away from walls)
      double *ngb, loc[3] = {0, 0, 0}, glob[3];
      PetscCall(r_.parts.get(field::neighbours, &ngb));
      for (int i = 0; i < p.n; ++i)
        if (p.fixed[i] == 0) loc[0] += ngb[i], loc[1] += ngb[i] * ngb[i], loc[2] += 1;
      PetscCall(r_.parts.restore(field::neighbours, &ngb));
      PetscCallMPI(MPI_Allreduce(loc, glob, 3, MPI_DOUBLE, MPI_SUM, comm_));
      const double mean = glob[2] > 0 ? glob[0] / glob[2] : 0.0;
      const double var = glob[2] > 0 ? std::max(glob[1] / glob[2] - mean * mean, 0.0) : 0.0;
      row.push_back({"disorder_neighbours", mean > 0 ? std::sqrt(var) / mean : 0.0});
    }
    PetscCall(scene_.timeseries(comm_, cfg_, r_.box, p, r_.t, row));
    PetscFunctionReturn(PETSC_SUCCESS);
  }));
  if (rank_ == 0) {
    const std::string path = cfg_.output_dir + "/timeseries.csv";
    std::ofstream out(path, r_.series_header ? std::ios::app : std::ios::trunc);
    if (!r_.series_header) {
      for (size_t k = 0; k < row.size(); ++k) out << (k ? "," : "") << row[k].first;
      out << "\n";
      r_.series_header = true;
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

template class RunOutput<1>;
template class RunOutput<2>;
template class RunOutput<3>;

} // namespace run_detail
} // namespace sph
