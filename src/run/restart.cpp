// Restart: resuming from a snapshot's run state, kdk's cached derivative, wall-clock checkpoints.
#include "run/simulation_impl.hpp"

namespace sph {
namespace run_detail {

/// The restart's particles, this rank's rows [start, start + count): the state from /PartType0 (or
/// its double copy), support radii, module state and kdk's cache from /RestartState/Particles.
template <int D>
PetscErrorCode RunRestart<D>::read_restart_particles(const SnapshotReader &r, long long start,
                                                     long long count) {
  PetscFunctionBeginUser;
  const std::string rs = "/RestartState", rp = "/RestartState/Particles/";
  auto source = [&](const char *restart_name, const char *name) {
    return r.exists(rp + restart_name) ? rp + restart_name : std::string("/PartType0/") + name;
  };
  std::vector<double> x, v, m, u, H;
  std::vector<long long> ids;
  r.read_rows(source(field::coordinates, "Coordinates"), start, count, D, x);
  r.read_rows(source(field::velocity, "Velocities"), start, count, D, v);
  r.read_rows(source(field::mass, "Masses"), start, count, 1, m);
  r.read_rows(source(field::u, "InternalEnergy"), start, count, 1, u);
  r.read_rows(rp + field::H, start, count, 1, H);
  r.read_ints("/PartType0/ParticleIDs", start, count, ids);
  std::vector<ParticleInit> mine(static_cast<size_t>(count));
  for (long long i = 0; i < count; ++i) {
    ParticleInit &q = mine[i];
    for (int a = 0; a < D; ++a) q.x[a] = x[D * i + a], q.v[a] = v[D * i + a];
    q.m = m[i], q.u = u[i], q.H = H[i], q.id = ids[i];
  }
  PetscCall(r_.setup->register_fields());
  PetscCall(r_.parts.append(mine));
  PetscCall(r_.setup->init_module_state());
  for (const auto &f : r_.parts.real_fields) { // every stored field this configuration has
    const std::string name = f.first;
    if (name == field::coordinates || name == field::velocity || name == field::mass || name == field::u ||
        name == field::H || !r.exists(rp + name))
      continue;
    std::vector<double> buf;
    r.read_rows(rp + name, start, count, f.second, buf);
    double *p;
    PetscCall(r_.parts.get(name.c_str(), &p));
    std::copy(buf.begin(), buf.end(), p);
    PetscCall(r_.parts.restore(name.c_str(), &p));
  }
  r_.restart_kdk_valid = r.attr(rs, "KDKCacheValid", 0) > 0 && r.exists(rp + "kdk_rhs");
  if (r_.restart_kdk_valid) { // the cache in the carrier fields (as through a rebuild)
    int nc = 0;
    r.rows(rp + "kdk_rhs", &nc);
    std::vector<double> buf;
    r.read_rows(rp + "kdk_rhs", start, count, nc, buf);
    double *acc, *du, *ad = nullptr;
    PetscCall(r_.parts.get(field::accel, &acc));
    PetscCall(r_.parts.get(field::du_dt, &du));
    if (r_.parts.has(field::alpha_dt)) PetscCall(r_.parts.get(field::alpha_dt, &ad));
    for (long long i = 0; i < count; ++i) {
      for (int a = 0; a < D; ++a) acc[D * i + a] = buf[nc * i + a];
      du[i] = buf[nc * i + D];
      if (ad) ad[i] = nc > D + 1 ? buf[nc * i + D + 1] : 0.0;
    }
    if (ad) PetscCall(r_.parts.restore(field::alpha_dt, &ad));
    PetscCall(r_.parts.restore(field::du_dt, &du));
    PetscCall(r_.parts.restore(field::accel, &acc));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> std::vector<RestartScalar> RunRestart<D>::restart_scalars() {
  std::vector<RestartScalar> v = {{"NextOutput", &r_.next_output, r_.t_end},
                                  {"NextDiagnostics", &r_.next_diag, r_.t_end},
                                  {"ToleranceScaleLength", &r_.tol_scale[0], 0},
                                  {"ToleranceScaleSpeed", &r_.tol_scale[1], 0},
                                  {"ToleranceScaleEnergy", &r_.tol_scale[2], 0},
                                  {"DtAdapt", &r_.dt_adapt, r_.dt},
                                  {"InitialKinetic", &r_.initial.kinetic, 0},
                                  {"InitialThermal", &r_.initial.thermal, 0},
                                  {"InitialPotential", &r_.initial.potential, 0},
                                  {"InitialMass", &r_.initial.mass, 0},
                                  {"MaxEnergyDrift", &r_.max_energy_drift, 0},
                                  {"AmbientTensionMax", &r_.ambient_tension_max, 0},
                                  {"AmbientTensionTime", &r_.ambient_tension_time, -1},
                                  {"BlockMidCycle", &r_.block_mid_cycle, 0}};
  for (int a = 0; a < 3; ++a) {
    v.push_back({std::string("InitialMomentum") + "XYZ"[a], &r_.initial.momentum[a], 0});
    v.push_back({std::string("InitialAngularMomentum") + "XYZ"[a], &r_.initial.L[a], 0});
  }
  return v;
}

/// The restart's loop scalars and what the last evaluation left for the next step.
template <int D> PetscErrorCode RunRestart<D>::read_restart_scalars(const SnapshotReader &r, double r_cut) {
  PetscFunctionBeginUser;
  const std::string rs = "/RestartState";
  r_.t = r.attr(rs, "Time", 0);
  r_.dt = r.attr(rs, "TimeStep", 0);
  r_.step = static_cast<long long>(r.attr(rs, "Step", 0));
  r_.t_end = cfg_.t_end;
  // An end time at or before the snapshot's would only rewrite the run's later snapshots and summary
  // (the restart writes into the run's directory) with this earlier state.
  PetscCheck(r_.t_end > r_.t * (1 + 1e-12), comm_, PETSC_ERR_USER,
             "-ts_max_time %g: the restart snapshot %s is at t = %.17g already; give a later end time",
             r_.t_end, cfg_.restart.c_str(), r_.t);
  r_.body = cfg_.gravity != Gravity::None;
  r_.n_fixed = static_cast<long long>(r.attr(rs, "FixedParticles", 0));
  r_.snapshot_index = static_cast<int>(r.attr(rs, "SnapshotNext", 0));
  for (const RestartScalar &v : restart_scalars()) *v.value = r.attr(rs, v.key.c_str(), v.fallback);
  scene_.restore_history([&](const std::string &name, double fallback) {
    return r.attr(rs, ("Scene" + name).c_str(), fallback);
  });
  r_.t_last_eval = r.attr(rs, "LastEvaluation", r_.t);
  r_.t_prev_eval = r.attr(rs, "PreviousEvaluation", r_.t);
  r_.dt_body = r.attr(rs, "DtBody", std::numeric_limits<double>::infinity());
  typename Hydro<D>::Memo memo = r_.hydro.memo();
  memo.stats.dt_cfl = r.attr(rs, "DtCFL", 0);
  memo.stats.dt_energy = r.attr(rs, "DtEnergy", 0);
  memo.stats.dt_force = r.attr(rs, "DtForce", 0);
  memo.stats.H_max = r.attr(rs, "HMax", 0);
  memo.stats.neighbours_mean = r.attr(rs, "NeighboursMean", 0);
  memo.stats.neighbours_min = r.attr(rs, "NeighboursMin", 0);
  memo.stats.neighbours_max = r.attr(rs, "NeighboursMax", 0);
  memo.r_cut = r_cut;
  r_.hydro.recall(memo);
  r_.rhs_evals = static_cast<long long>(r.attr(rs, "RHSEvaluations", 0));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// -restart snap.h5: the particles, module state, decomposition and loop scalars of the stored
/// run. On the rank count it was written with, each rank takes back its own slice in its own
/// order on the stored decomposition, so the run continues bitwise; on another count the slices
/// are redistributed (round-off level differences from the changed summation order).
template <int D> PetscErrorCode RunRestart<D>::restart_setup() {
  PetscFunctionBeginUser;
  const std::string &path = cfg_.restart;
  SnapshotReader r;
  PetscCheck(r.open(path, "-restart"), comm_, PETSC_ERR_FILE_OPEN, "%s", r.problem().c_str());
  const std::string rs = "/RestartState", rp = "/RestartState/Particles/";
  PetscCheck(r.has_attr(rs, "Ranks") && r.exists(rp + field::H), comm_, PETSC_ERR_FILE_UNEXPECTED,
             "-restart %s: not a restartable snapshot of this code (no /RestartState)", path.c_str());
  const int fdim = static_cast<int>(r.attr("/Header", "Dimension", 0));
  PetscCheck(fdim == D, comm_, PETSC_ERR_USER, "-restart %s: the snapshot holds a %d-D run, this run is %d-D",
             path.c_str(), fdim, D);
  const long long ntot = r.rows("/PartType0/Coordinates");
  PetscCheck(ntot > 0 && r.rows(rp + field::H) == ntot, comm_, PETSC_ERR_FILE_UNEXPECTED,
             "-restart %s: /PartType0 and /RestartState/Particles disagree on the particle count",
             path.c_str());
  {
    const std::vector<double> fbox = r.attrs("/Header", "BoxSize");
    for (int a = 0; a < D; ++a)
      PetscCheck(static_cast<int>(fbox.size()) > a &&
                     std::fabs(fbox[a] - r_.box.length[a]) <= 1e-12 * r_.box.length[a],
                 comm_, PETSC_ERR_USER,
                 "-restart %s: the snapshot's box (%g along axis %d) is not this scene's box (%g): the scene "
                 "options differ",
                 path.c_str(), static_cast<int>(fbox.size()) > a ? fbox[a] : 0.0, a, r_.box.length[a]);
  }
  const int ranks = static_cast<int>(r.attr(rs, "Ranks", 0));
  const std::vector<long long> counts = r.int_attr(rs, "RankCounts");
  const bool same = ranks == size_ && static_cast<int>(counts.size()) == size_;
  long long start = ntot * rank_ / size_, count = ntot * (rank_ + 1) / size_ - start;
  if (same) {
    start = 0;
    for (int q = 0; q < rank_; ++q) start += counts[q];
    count = counts[rank_];
  }
  r_.cell_hint = r.attr(rs, "CellHint", 0);
  const double r_cut = r.attr(rs, "RCut", 0);
  PetscCheck(r_.cell_hint > 0 && r_cut > 0, comm_, PETSC_ERR_FILE_UNEXPECTED,
             "-restart %s: incomplete /RestartState", path.c_str());
  if (same) {
    int cells[3], procs[3];
    const std::vector<long long> c = r.int_attr(rs, "Cells"), p = r.int_attr(rs, "ProcessGrid");
    std::array<std::vector<PetscInt>, 3> own;
    for (int a = 0; a < 3; ++a) {
      cells[a] = static_cast<int>(c.at(a)), procs[a] = static_cast<int>(p.at(a));
      const std::vector<long long> o = r.int_attr(rs, (std::string("Ownership") + "XYZ"[a]).c_str());
      own[a].assign(o.begin(), o.end());
    }
    PetscCall(r_.dom.create_fixed(comm_, r_.box, D, cells, procs, own));
  } else {
    PetscCall(r_.dom.create(comm_, r_.box, D, r_.cell_hint, r_cut * (1.0 + (size_ > 1 ? cfg_.halo_skin : 0.0))));
  }
  PetscCall(read_restart_particles(r, start, count));
  PetscCall(r_.parts.global_size(&r_.n_total));
  PetscCheck(r_.n_total == ntot, comm_, PETSC_ERR_PLIB, "lost particles while reading %s", path.c_str());
  if (!same) {
    if (size_ > 1) {
      PetscCall(r_.parts.migrate(r_.dom));
      r_.hydro.set_r_cut(r_cut);
      PetscCall(r_.setup->balanced_domain());
      PetscCall(r_.parts.migrate(r_.dom));
    }
    PetscCall(r_.parts.sort_by_cell(r_.dom));
  }
  PetscCall(Domain::imbalance(comm_, r_.parts.local_size(), &r_.imbalance));
  r_.imbalance_max = std::max(r_.imbalance, r.attr(rs, "ImbalanceMax", r_.imbalance));
  PetscCall(read_restart_scalars(r, r_cut));
  // Block time steps: between synchronisation points the particles are at different stages of their
  // steps, which the snapshot does not hold (an early stop, -ts_max_steps).
  PetscCheck(!(r_.block_mid_cycle > 0), comm_, PETSC_ERR_USER,
             "-restart %s: written between the synchronisation points of -ts_type kdk_block (an early stop or "
             "-ts_max_steps); restart from a snapshot at an output time",
             cfg_.restart.c_str());
  PetscCall(r_.setup->create_state());
  PetscCall(VecDuplicate(r_.U, &r_.F));
  if (cfg_.ii) {
    r_.ii = std::make_unique<IIRun<D>>(comm_, cfg_, r_.hydro, r_.parts);
    PetscCall(r_.ii->create(true)); // appends to the run's ii_solver.csv
  }
  r_.restarted = true;
  r_.wall_setup = MPI_Wtime() - r_.wall_start;
  PetscCall(PetscPrintf(comm_, "restart: %s at t = %.6g, step %lld (%s)\n", path.c_str(), r_.t, r_.step,
                        same ? "same ranks: stored decomposition and order"
                             : "redistributed over a new rank count"));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// A restarted run appends to timeseries.csv in its output directory, dropping rows past the
/// restart time (left by a run that went further); a new directory starts a new file.
template <int D> PetscErrorCode RunRestart<D>::restart_timeseries() {
  PetscFunctionBeginUser;
  if (rank_ != 0) PetscFunctionReturn(PETSC_SUCCESS);
  const std::string path = cfg_.output_dir + "/timeseries.csv";
  std::ifstream in(path);
  r_.series_header = false;
  if (!in) PetscFunctionReturn(PETSC_SUCCESS);
  std::string line, kept;
  bool header = true;
  while (std::getline(in, line)) {
    if (header) {
      kept += line + "\n", header = false;
      continue;
    }
    if (std::strtod(line.c_str(), nullptr) <= r_.t * (1 + 1e-12) + 1e-300) kept += line + "\n";
  }
  in.close();
  std::ofstream out(path + ".tmp");
  out << kept;
  out.close();
  PetscCheck(out.good() && std::rename((path + ".tmp").c_str(), path.c_str()) == 0, PETSC_COMM_SELF,
             PETSC_ERR_FILE_WRITE, "cannot write %s", path.c_str());
  r_.series_header = !header;
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode RunRestart<D>::stash_kdk_cache(bool *valid) {
  PetscFunctionBeginUser;
  Vec Fc = nullptr;
  PetscBool ok = PETSC_FALSE;
  if (r_.ts()) PetscCall(TSKDKGetCachedRHS(r_.ts(), &Fc, &ok));
  *valid = ok;
  if (!ok) PetscFunctionReturn(PETSC_SUCCESS);
  const double *f;
  double *acc, *du;
  PetscCall(VecGetArrayRead(Fc, &f));
  PetscCall(r_.parts.get(field::accel, &acc));
  PetscCall(r_.parts.get(field::du_dt, &du));
  std::copy(f + D * r_.n, f + 2 * D * r_.n, acc);
  std::copy(f + 2 * D * r_.n, f + (2 * D + 1) * r_.n, du);
  PetscCall(r_.parts.restore(field::du_dt, &du));
  PetscCall(r_.parts.restore(field::accel, &acc));
  if (r_.parts.has(field::alpha_dt)) {
    double *ad;
    PetscCall(r_.parts.get(field::alpha_dt, &ad));
    std::copy(f + r_.block(0), f + r_.block(0) + r_.n, ad);
    PetscCall(r_.parts.restore(field::alpha_dt, &ad));
  }
  PetscCall(VecRestoreArrayRead(Fc, &f));
  if (cfg_.block_steps) { // kdk_block: each particle's allowed step
    std::vector<double> steps;
    PetscCall(TSKDKBlockGetSteps(r_.ts(), &steps));
    double *s;
    PetscCall(r_.parts.get(field::dt_block, &s));
    if (steps.size() == static_cast<size_t>(r_.n)) std::copy(steps.begin(), steps.end(), s);
    else std::fill(s, s + r_.n, 0.0);
    PetscCall(r_.parts.restore(field::dt_block, &s));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode RunRestart<D>::install_kdk_cache() {
  PetscFunctionBeginUser;
  double *f, *v, *acc, *du;
  PetscCall(VecGetArray(r_.F, &f));
  PetscCall(r_.parts.get(field::velocity, &v));
  PetscCall(r_.parts.get(field::accel, &acc));
  PetscCall(r_.parts.get(field::du_dt, &du));
  std::copy(v, v + D * r_.n, f);
  std::copy(acc, acc + D * r_.n, f + D * r_.n);
  std::copy(du, du + r_.n, f + 2 * D * r_.n);
  for (size_t k = 0; k < r_.state_fields.size(); ++k)
    std::fill(f + r_.block(static_cast<int>(k)), f + r_.block(static_cast<int>(k)) + r_.n, 0.0);
  if (r_.parts.has(field::alpha_dt)) {
    double *ad;
    PetscCall(r_.parts.get(field::alpha_dt, &ad));
    std::copy(ad, ad + r_.n, f + r_.block(0));
    PetscCall(r_.parts.restore(field::alpha_dt, &ad));
  }
  PetscCall(r_.parts.restore(field::du_dt, &du));
  PetscCall(r_.parts.restore(field::accel, &acc));
  PetscCall(r_.parts.restore(field::velocity, &v));
  PetscCall(VecRestoreArray(r_.F, &f));
  PetscCall(TSKDKSetCachedRHS(r_.ts(), r_.F));
  if (cfg_.block_steps) { // kdk_block: the allowed steps, if they were kept (> 0); else it evaluates again
    double *s;
    PetscCall(r_.parts.get(field::dt_block, &s));
    int ok = std::all_of(s, s + r_.n, [](double x) { return x > 0; }), all = ok;
    PetscCallMPI(MPI_Allreduce(&ok, &all, 1, MPI_INT, MPI_MIN, comm_));
    if (all) PetscCall(TSKDKBlockSetSteps(r_.ts(), s, r_.n));
    PetscCall(r_.parts.restore(field::dt_block, &s));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Wall-clock checkpoints (-checkpoint_interval): restartable snapshots, the last two kept.
template <int D> PetscErrorCode RunRestart<D>::checkpoint() {
  PetscFunctionBeginUser;
  if (!(cfg_.checkpoint_interval > 0) || !r_.stepper->synchronised()) PetscFunctionReturn(PETSC_SUCCESS);
  int due = MPI_Wtime() - r_.last_checkpoint >= cfg_.checkpoint_interval;
  PetscCallMPI(MPI_Bcast(&due, 1, MPI_INT, 0, comm_)); // rank 0's clock decides for all
  if (!due) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(r_.out->write_output(Output::Checkpoint));
  r_.last_checkpoint = MPI_Wtime();
  PetscFunctionReturn(PETSC_SUCCESS);
}

template class RunRestart<1>;
template class RunRestart<2>;
template class RunRestart<3>;

} // namespace run_detail
} // namespace sph
