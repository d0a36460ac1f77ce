// Restart: resuming from a snapshot's run state, kdk's cached derivative, wall-clock checkpoints.
#include "run/simulation_impl.hpp"

namespace sph {
namespace run_detail {

/// The restart's particles, this rank's rows [start, start + count): the state from /PartType0 (or
/// its double copy), support radii, module state and kdk's cache from /RestartState/Particles.
template <int D>
PetscErrorCode Simulation<D>::read_restart_particles(const SnapshotReader &r, long long start,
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
  PetscCall(register_fields());
  PetscCall(parts_.append(mine));
  PetscCall(init_module_state());
  for (const auto &f : parts_.real_fields) { // every stored field this configuration has
    const std::string name = f.first;
    if (name == field::coordinates || name == field::velocity || name == field::mass || name == field::u ||
        name == field::H || !r.exists(rp + name))
      continue;
    std::vector<double> buf;
    r.read_rows(rp + name, start, count, f.second, buf);
    double *p;
    PetscCall(parts_.get(name.c_str(), &p));
    std::copy(buf.begin(), buf.end(), p);
    PetscCall(parts_.restore(name.c_str(), &p));
  }
  restart_kdk_valid_ = r.attr(rs, "KDKCacheValid", 0) > 0 && r.exists(rp + "kdk_rhs");
  if (restart_kdk_valid_) { // the cache in the carrier fields (as through a rebuild)
    int nc = 0;
    r.rows(rp + "kdk_rhs", &nc);
    std::vector<double> buf;
    r.read_rows(rp + "kdk_rhs", start, count, nc, buf);
    double *acc, *du, *ad = nullptr;
    PetscCall(parts_.get(field::accel, &acc));
    PetscCall(parts_.get(field::du_dt, &du));
    if (parts_.has(field::alpha_dt)) PetscCall(parts_.get(field::alpha_dt, &ad));
    for (long long i = 0; i < count; ++i) {
      for (int a = 0; a < D; ++a) acc[D * i + a] = buf[nc * i + a];
      du[i] = buf[nc * i + D];
      if (ad) ad[i] = nc > D + 1 ? buf[nc * i + D + 1] : 0.0;
    }
    if (ad) PetscCall(parts_.restore(field::alpha_dt, &ad));
    PetscCall(parts_.restore(field::du_dt, &du));
    PetscCall(parts_.restore(field::accel, &acc));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> std::vector<typename Simulation<D>::RestartScalar> Simulation<D>::restart_scalars() {
  std::vector<RestartScalar> v = {{"NextOutput", &next_output_, t_end_},
                                  {"NextDiagnostics", &next_diag_, t_end_},
                                  {"ToleranceScaleLength", &tol_scale_[0], 0},
                                  {"ToleranceScaleSpeed", &tol_scale_[1], 0},
                                  {"ToleranceScaleEnergy", &tol_scale_[2], 0},
                                  {"DtAdapt", &dt_adapt_, dt_},
                                  {"InitialKinetic", &initial_.kinetic, 0},
                                  {"InitialThermal", &initial_.thermal, 0},
                                  {"InitialPotential", &initial_.potential, 0},
                                  {"InitialMass", &initial_.mass, 0},
                                  {"MaxEnergyDrift", &max_energy_drift_, 0},
                                  {"AmbientTensionMax", &ambient_tension_max_, 0},
                                  {"AmbientTensionTime", &ambient_tension_time_, -1}};
  for (int a = 0; a < 3; ++a) {
    v.push_back({std::string("InitialMomentum") + "XYZ"[a], &initial_.momentum[a], 0});
    v.push_back({std::string("InitialAngularMomentum") + "XYZ"[a], &initial_.L[a], 0});
  }
  return v;
}

/// The restart's loop scalars and what the last evaluation left for the next step.
template <int D> PetscErrorCode Simulation<D>::read_restart_scalars(const SnapshotReader &r, double r_cut) {
  PetscFunctionBeginUser;
  const std::string rs = "/RestartState";
  t_ = r.attr(rs, "Time", 0);
  dt_ = r.attr(rs, "TimeStep", 0);
  step_ = static_cast<long long>(r.attr(rs, "Step", 0));
  t_end_ = cfg_.t_end;
  // An end time at or before the snapshot's would only rewrite the run's later snapshots and summary
  // (the restart writes into the run's directory) with this earlier state.
  PetscCheck(t_end_ > t_ * (1 + 1e-12), comm_, PETSC_ERR_USER,
             "-ts_max_time %g: the restart snapshot %s is at t = %.17g already; give a later end time",
             t_end_, cfg_.restart.c_str(), t_);
  body_ = cfg_.gravity != Gravity::None;
  n_fixed_ = static_cast<long long>(r.attr(rs, "FixedParticles", 0));
  snapshot_index_ = static_cast<int>(r.attr(rs, "SnapshotNext", 0));
  for (const RestartScalar &v : restart_scalars()) *v.value = r.attr(rs, v.key.c_str(), v.fallback);
  scene_.restore_history([&](const std::string &name, double fallback) {
    return r.attr(rs, ("Scene" + name).c_str(), fallback);
  });
  t_last_eval_ = r.attr(rs, "LastEvaluation", t_);
  t_prev_eval_ = r.attr(rs, "PreviousEvaluation", t_);
  dt_body_ = r.attr(rs, "DtBody", std::numeric_limits<double>::infinity());
  typename Hydro<D>::Memo memo = hydro_.memo();
  memo.stats.dt_cfl = r.attr(rs, "DtCFL", 0);
  memo.stats.dt_energy = r.attr(rs, "DtEnergy", 0);
  memo.stats.dt_force = r.attr(rs, "DtForce", 0);
  memo.stats.H_max = r.attr(rs, "HMax", 0);
  memo.stats.neighbours_mean = r.attr(rs, "NeighboursMean", 0);
  memo.stats.neighbours_min = r.attr(rs, "NeighboursMin", 0);
  memo.stats.neighbours_max = r.attr(rs, "NeighboursMax", 0);
  memo.r_cut = r_cut;
  hydro_.recall(memo);
  rhs_evals_ = static_cast<long long>(r.attr(rs, "RHSEvaluations", 0));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// -restart snap.h5: the particles, module state, decomposition and loop scalars of the stored
/// run. On the rank count it was written with, each rank takes back its own slice in its own
/// order on the stored decomposition, so the run continues bitwise; on another count the slices
/// are redistributed (round-off level differences from the changed summation order).
template <int D> PetscErrorCode Simulation<D>::restart_setup() {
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
                     std::fabs(fbox[a] - box_.length[a]) <= 1e-12 * box_.length[a],
                 comm_, PETSC_ERR_USER,
                 "-restart %s: the snapshot's box (%g along axis %d) is not this scene's box (%g): the scene "
                 "options differ",
                 path.c_str(), static_cast<int>(fbox.size()) > a ? fbox[a] : 0.0, a, box_.length[a]);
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
  cell_hint_ = r.attr(rs, "CellHint", 0);
  const double r_cut = r.attr(rs, "RCut", 0);
  PetscCheck(cell_hint_ > 0 && r_cut > 0, comm_, PETSC_ERR_FILE_UNEXPECTED,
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
    PetscCall(dom_.create_fixed(comm_, box_, D, cells, procs, own));
  } else {
    PetscCall(dom_.create(comm_, box_, D, cell_hint_, r_cut * (1.0 + (size_ > 1 ? cfg_.halo_skin : 0.0))));
  }
  PetscCall(read_restart_particles(r, start, count));
  PetscCall(parts_.global_size(&n_total_));
  PetscCheck(n_total_ == ntot, comm_, PETSC_ERR_PLIB, "lost particles while reading %s", path.c_str());
  if (!same) {
    if (size_ > 1) {
      PetscCall(parts_.migrate(dom_));
      hydro_.set_r_cut(r_cut);
      PetscCall(balanced_domain());
      PetscCall(parts_.migrate(dom_));
    }
    PetscCall(parts_.sort_by_cell(dom_));
  }
  PetscCall(Domain::imbalance(comm_, parts_.local_size(), &imbalance_));
  imbalance_max_ = std::max(imbalance_, r.attr(rs, "ImbalanceMax", imbalance_));
  PetscCall(read_restart_scalars(r, r_cut));
  PetscCall(create_state());
  PetscCall(VecDuplicate(U_, &F_));
  if (cfg_.ii) {
    ii_ = std::make_unique<IIRun<D>>(comm_, cfg_, hydro_, parts_);
    PetscCall(ii_->create(true)); // appends to the run's ii_solver.csv
  }
  restarted_ = true;
  wall_setup_ = MPI_Wtime() - wall_start_;
  PetscCall(PetscPrintf(comm_, "restart: %s at t = %.6g, step %lld (%s)\n", path.c_str(), t_, step_,
                        same ? "same ranks: stored decomposition and order"
                             : "redistributed over a new rank count"));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// A restarted run appends to timeseries.csv in its output directory, dropping rows past the
/// restart time (left by a run that went further); a new directory starts a new file.
template <int D> PetscErrorCode Simulation<D>::restart_timeseries() {
  PetscFunctionBeginUser;
  if (rank_ != 0) PetscFunctionReturn(PETSC_SUCCESS);
  const std::string path = cfg_.output_dir + "/timeseries.csv";
  std::ifstream in(path);
  series_header_ = false;
  if (!in) PetscFunctionReturn(PETSC_SUCCESS);
  std::string line, kept;
  bool header = true;
  while (std::getline(in, line)) {
    if (header) {
      kept += line + "\n", header = false;
      continue;
    }
    if (std::strtod(line.c_str(), nullptr) <= t_ * (1 + 1e-12) + 1e-300) kept += line + "\n";
  }
  in.close();
  std::ofstream out(path + ".tmp");
  out << kept;
  out.close();
  PetscCheck(out.good() && std::rename((path + ".tmp").c_str(), path.c_str()) == 0, PETSC_COMM_SELF,
             PETSC_ERR_FILE_WRITE, "cannot write %s", path.c_str());
  series_header_ = !header;
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode Simulation<D>::stash_kdk_cache(bool *valid) {
  PetscFunctionBeginUser;
  Vec Fc = nullptr;
  PetscBool ok = PETSC_FALSE;
  if (ts()) PetscCall(TSKDKGetCachedRHS(ts(), &Fc, &ok));
  *valid = ok;
  if (!ok) PetscFunctionReturn(PETSC_SUCCESS);
  const double *f;
  double *acc, *du;
  PetscCall(VecGetArrayRead(Fc, &f));
  PetscCall(parts_.get(field::accel, &acc));
  PetscCall(parts_.get(field::du_dt, &du));
  std::copy(f + D * n_, f + 2 * D * n_, acc);
  std::copy(f + 2 * D * n_, f + (2 * D + 1) * n_, du);
  PetscCall(parts_.restore(field::du_dt, &du));
  PetscCall(parts_.restore(field::accel, &acc));
  if (parts_.has(field::alpha_dt)) {
    double *ad;
    PetscCall(parts_.get(field::alpha_dt, &ad));
    std::copy(f + block(0), f + block(0) + n_, ad);
    PetscCall(parts_.restore(field::alpha_dt, &ad));
  }
  PetscCall(VecRestoreArrayRead(Fc, &f));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode Simulation<D>::install_kdk_cache() {
  PetscFunctionBeginUser;
  double *f, *v, *acc, *du;
  PetscCall(VecGetArray(F_, &f));
  PetscCall(parts_.get(field::velocity, &v));
  PetscCall(parts_.get(field::accel, &acc));
  PetscCall(parts_.get(field::du_dt, &du));
  std::copy(v, v + D * n_, f);
  std::copy(acc, acc + D * n_, f + D * n_);
  std::copy(du, du + n_, f + 2 * D * n_);
  for (size_t k = 0; k < state_fields_.size(); ++k)
    std::fill(f + block(static_cast<int>(k)), f + block(static_cast<int>(k)) + n_, 0.0);
  if (parts_.has(field::alpha_dt)) {
    double *ad;
    PetscCall(parts_.get(field::alpha_dt, &ad));
    std::copy(ad, ad + n_, f + block(0));
    PetscCall(parts_.restore(field::alpha_dt, &ad));
  }
  PetscCall(parts_.restore(field::du_dt, &du));
  PetscCall(parts_.restore(field::accel, &acc));
  PetscCall(parts_.restore(field::velocity, &v));
  PetscCall(VecRestoreArray(F_, &f));
  PetscCall(TSKDKSetCachedRHS(ts(), F_));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Wall-clock checkpoints (-checkpoint_interval): restartable snapshots, the last two kept.
template <int D> PetscErrorCode Simulation<D>::checkpoint() {
  PetscFunctionBeginUser;
  if (!(cfg_.checkpoint_interval > 0)) PetscFunctionReturn(PETSC_SUCCESS);
  int due = MPI_Wtime() - last_checkpoint_ >= cfg_.checkpoint_interval;
  PetscCallMPI(MPI_Bcast(&due, 1, MPI_INT, 0, comm_)); // rank 0's clock decides for all
  if (!due) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(write_output(Output::Checkpoint));
  last_checkpoint_ = MPI_Wtime();
  PetscFunctionReturn(PETSC_SUCCESS);
}

template class Simulation<1>;
template class Simulation<2>;
template class Simulation<3>;

} // namespace run_detail
} // namespace sph
