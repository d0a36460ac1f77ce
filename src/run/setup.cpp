// Set-up: the scene's particles, the swarm fields, the state vector, the domain and its rebuilds.
#include "run/simulation_impl.hpp"

namespace sph {
namespace run_detail {

template <int D> PetscErrorCode Simulation<D>::check_particles(const std::vector<ParticleInit> &p) {
  PetscFunctionBeginUser;
  long long bad = -1;
  const char *what = "";
  for (const ParticleInit &q : p) {
    bool ok =
        std::isfinite(q.m) && q.m > 0 && std::isfinite(q.u) && q.u >= 0 && std::isfinite(q.H) && q.H > 0;
    for (int a = 0; a < D; ++a) ok = ok && std::isfinite(q.x[a]) && std::isfinite(q.v[a]);
    for (int a = 0; a < D; ++a)
      if ((!box_.periodic(a) || scene_.distributed()) && (q.x[a] < box_.lo[a] || q.x[a] > box_.hi(a)))
        ok = false;
    if (!ok) {
      bad = q.id;
      what = !(std::isfinite(q.m) && q.m > 0)    ? "mass"
             : !(std::isfinite(q.u) && q.u >= 0) ? "internal energy"
             : !(std::isfinite(q.H) && q.H > 0)  ? "smoothing length"
                                                 : "position (outside the box) or velocity";
      break;
    }
  }
  long long gbad;
  PetscCallMPI(MPI_Allreduce(&bad, &gbad, 1, MPI_LONG_LONG, MPI_MAX, comm_));
  if (gbad >= 0) {
    // Name the field from the rank that found it.
    int has = bad == gbad, owner = 0, any;
    int me = has ? rank_ : size_;
    PetscCallMPI(MPI_Allreduce(&me, &any, 1, MPI_INT, MPI_MIN, comm_));
    owner = any;
    char buf[64] = {0};
    if (rank_ == owner) std::snprintf(buf, sizeof buf, "%s", what);
    PetscCallMPI(MPI_Bcast(buf, sizeof buf, MPI_CHAR, owner, comm_));
    SETERRQ(comm_, PETSC_ERR_USER, "initial condition: particle id %lld has an invalid %s", gbad, buf);
  }
  // IDs from a file must be unique (the built-in scenes number their particles): each id is sent to
  // the rank id mod P, which sorts what it receives.
  if (scene_.distributed()) {
    std::vector<int> scount(size_, 0), rcount(size_), sdisp(size_ + 1, 0), rdisp(size_ + 1, 0);
    auto owner = [this](long long id) {
      return static_cast<int>(static_cast<unsigned long long>(id) % size_);
    };
    for (const ParticleInit &q : p) ++scount[owner(q.id)];
    PetscCallMPI(MPI_Alltoall(scount.data(), 1, MPI_INT, rcount.data(), 1, MPI_INT, comm_));
    for (int r = 0; r < size_; ++r) sdisp[r + 1] = sdisp[r] + scount[r], rdisp[r + 1] = rdisp[r] + rcount[r];
    std::vector<long long> send(p.size()), recv(rdisp[size_]);
    std::vector<int> fill(sdisp.begin(), sdisp.end() - 1);
    for (const ParticleInit &q : p) send[fill[owner(q.id)]++] = q.id;
    PetscCallMPI(MPI_Alltoallv(send.data(), scount.data(), sdisp.data(), MPI_LONG_LONG, recv.data(),
                               rcount.data(), rdisp.data(), MPI_LONG_LONG, comm_));
    std::sort(recv.begin(), recv.end());
    long long dup = LLONG_MAX, gdup;
    for (size_t k = 1; k < recv.size(); ++k)
      if (recv[k] == recv[k - 1]) dup = std::min(dup, recv[k]);
    PetscCallMPI(MPI_Allreduce(&dup, &gdup, 1, MPI_LONG_LONG, MPI_MIN, comm_));
    PetscCheck(
        gdup == LLONG_MAX, comm_, PETSC_ERR_USER,
        "initial condition: particle id %lld is used by more than one particle (ParticleIDs must be unique)",
        gdup);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Registers the swarm fields: the common ones plus those of the active modules only (a module
/// that is off costs nothing); the state blocks of the Vec follow u.
template <int D> PetscErrorCode Simulation<D>::register_fields() {
  PetscFunctionBeginUser;
  state_fields_.clear();
  std::vector<std::pair<std::string, int>> extra;
  const SwitchModule &sw = switch_module(cfg_.av_switch);
  if (sw.alpha_state) {
    extra.push_back({field::alpha, 1}), extra.push_back({field::alpha_dt, 1});
    state_fields_.push_back(field::alpha);
  }
  for (const SwitchModule::Field &f : sw.fields)
    extra.push_back({f.name, f.components > 0 ? f.components : D});
  if (cfg_.ac_type == ACType::Sphenix) {
    for (const char *f : {field::alpha_diff, field::laplace_u, field::alpha_max_ngb}) extra.push_back({f, 1});
    state_fields_.push_back(field::alpha_diff);
  }
  if (cfg_.formulation == Formulation::DISPH) extra.push_back({field::energy_density, 1});
  if (cfg_.ii) extra.push_back({field::ii_velocity, D});
  PetscCall(parts_.create(comm_, D, extra));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Initial values of the module state fields (alpha of the time-dependent switches, alpha_D).
template <int D> PetscErrorCode Simulation<D>::init_module_state() {
  PetscFunctionBeginUser;
  {
    const int n = parts_.local_size();
    if (parts_.has(field::alpha)) {
      double *a;
      PetscCall(parts_.get(field::alpha, &a));
      std::fill(a, a + n, cfg_.av_alpha_initial);
      PetscCall(parts_.restore(field::alpha, &a));
    }
    if (parts_.has(field::alpha_diff)) {
      double *a;
      PetscCall(parts_.get(field::alpha_diff, &a));
      std::fill(a, a + n, cfg_.ac_alpha);
      PetscCall(parts_.restore(field::alpha_diff, &a));
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Pass 1 over the scene: the particle count and the largest support-radius guess, which sets the
/// background cells and the first halo depth.
template <int D> PetscErrorCode Simulation<D>::count_scene(double *hmax, long long *count) {
  PetscFunctionBeginUser;
  // The count stops at what the ranks' memory can hold, so an impossible -scene_resolution is an
  // error here rather than an allocation that takes the machine down (or a count that never ends).
  double budget = rank_memory_budget(comm_), total_budget = budget;
  PetscCallMPI(MPI_Allreduce(&budget, &total_budget, 1, MPI_DOUBLE, MPI_SUM, comm_));
  const double fit = (scene_.distributed() ? budget : total_budget) / kBytesPerParticle[D];
  const long long limit = cfg_.check_memory && fit < 9e18 ? static_cast<long long>(fit) : LLONG_MAX;
  struct TooMany {};
  int over = 0;
  try {
    scene_.generate(cfg_, box_, [&](const ParticleInit &p) {
      *hmax = std::max(*hmax, cfg_.h_max > 0 ? std::min(p.H, cfg_.h_max) : p.H); // as pass 2 caps it
      if (++*count > limit) throw TooMany{};
    });
  } catch (const TooMany &) {
    over = 1;
  }
  {
    int o = over;
    PetscCallMPI(MPI_Allreduce(&o, &over, 1, MPI_INT, MPI_MAX, comm_));
  }
  PetscCheck(
      !over, comm_, PETSC_ERR_USER,
      "-scene_resolution %d: the scene has more than %.3g particles, which at about %.1f kB each (%d-D) "
      "exceed the %.3g GB of memory available to the ranks; lower -scene_resolution, use more nodes, "
      "or -check_memory false",
      cfg_.resolution, fit * (scene_.distributed() ? size_ : 1), kBytesPerParticle[D] / 1e3, D,
      total_budget / 1e9);
  if (scene_.distributed()) { // each rank holds a share: the totals are global
    double h = *hmax;
    long long c = *count;
    PetscCallMPI(MPI_Allreduce(&h, hmax, 1, MPI_DOUBLE, MPI_MAX, comm_));
    PetscCallMPI(MPI_Allreduce(&c, count, 1, MPI_LONG_LONG, MPI_SUM, comm_));
  }
  PetscCheck(*count > 0, comm_, PETSC_ERR_USER, "the scene produced no particles (-scene_resolution %d)",
             cfg_.resolution);
  PetscCheck(*hmax > 0 && std::isfinite(*hmax), comm_, PETSC_ERR_USER,
             "the initial support radius %g is not positive (check -sph_eta)", *hmax);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Pass 2 over the scene: the particles this rank owns, with -sph_h_max and -scene_jitter applied.
template <int D> void Simulation<D>::own_particles(std::vector<ParticleInit> *mine) {
  // File input is checked as read (a box that does not contain the particles is an error);
  // generated scenes may place particles on periodic images, which are wrapped.
  // -scene_jitter: every free particle moves by a uniform amount in [-1, 1] x jitter / resolution per
  // axis, a function of the seed, its ID and the axis only (the same on any number of ranks); a
  // displacement across a wall is mirrored back inside.
  const double jitter = cfg_.scene_jitter / cfg_.resolution;
  auto uniform = [&](std::int64_t id, int a) {
    std::uint64_t z = static_cast<std::uint64_t>(cfg_.scene_seed) << 40;
    z ^= static_cast<std::uint64_t>(id) * 3u + static_cast<std::uint64_t>(a);
    return 2.0 * mix_uniform(z + 0x9e3779b97f4a7c15ULL) - 1.0;
  };
  scene_.generate(cfg_, box_, [&](const ParticleInit &p) {
    ParticleInit q = p;
    if (cfg_.h_max > 0) q.H = std::min(q.H, cfg_.h_max); // -sph_h_max bounds the first guess too
    if (jitter > 0 && !q.fixed)
      for (int a = 0; a < D; ++a) {
        q.x[a] += jitter * uniform(q.id, a);
        if (!box_.periodic(a)) {
          if (q.x[a] < box_.lo[a]) q.x[a] = 2 * box_.lo[a] - q.x[a];
          if (q.x[a] > box_.hi(a)) q.x[a] = 2 * box_.hi(a) - q.x[a];
        } else if (scene_.distributed()) { // generated scenes are wrapped below
          if (q.x[a] < box_.lo[a]) q.x[a] += box_.length[a];
          if (q.x[a] >= box_.hi(a)) q.x[a] -= box_.length[a];
        }
      }
    if (!scene_.distributed())
      for (int a = 0; a < D; ++a)
        if (box_.periodic(a)) {
          double y = std::fmod(q.x[a] - box_.lo[a], box_.length[a]);
          if (y < 0) y += box_.length[a];
          q.x[a] = box_.lo[a] + y;
        }
    if (scene_.distributed() || dom_.owner(q.x) == rank_) mine->push_back(q);
  });
}

/// -sph_h_max below what the initial state needs leaves particles short of their neighbours (their
/// density from fewer, the step set by the capped H): said once, as the bound may be meant for a few
/// outliers of an IC file.
template <int D> PetscErrorCode Simulation<D>::warn_h_capped() {
  PetscFunctionBeginUser;
  long long capped = hydro_.stats().h_capped, all;
  PetscCallMPI(MPI_Allreduce(&capped, &all, 1, MPI_LONG_LONG, MPI_SUM, comm_));
  if (all > 0)
    PetscCall(
        PetscPrintf(comm_,
                    "sph: warning: -sph_h_max %g holds %lld of %lld particles of the initial state below "
                    "their neighbour target\n",
                    cfg_.h_max, all, static_cast<long long>(n_total_)));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Velocities the initial state derives: the velocity separation's particle velocities, and the
/// rotation equilibrium of a disc in a point-mass potential.
template <int D> PetscErrorCode Simulation<D>::initial_velocities() {
  PetscFunctionBeginUser;
  if (cfg_.ii) {
    // The scene's velocities are the fluid velocity u: the particle velocities V follow from the
    // solve at the converged support radii (filter form: V for the first drift and the snapshot;
    // mass-matrix form: V becomes the state, whose smoothing S V is then close to u).
    PetscCall(ii_->drift({step_, t_}, n_, U_, nullptr, 0));
    if (cfg_.ii_thermal_particle && !cfg_.ii_mass_matrix) PetscCall(evaluate(U_, F_, t_)); // du/dt with V
    if (cfg_.ii_mass_matrix) {
      double *u, *V;
      PetscCall(VecGetArray(U_, &u));
      PetscCall(parts_.get(field::ii_velocity, &V));
      std::copy(V, V + D * n_, u + D * n_);
      PetscCall(parts_.restore(field::ii_velocity, &V));
      PetscCall(VecRestoreArray(U_, &u));
      PetscCall(evaluate(U_, F_, t_));
    }
    PetscCall(unpack());
  }
  if (D == 2 && cfg_.gravity == Gravity::Point && scene_.rotation_equilibrium() &&
      cfg_.rotation_equilibrium) {
    // v_phi from the measured radial acceleration (twice: the viscosity sees the new velocities).
    for (int pass = 0; pass < 2; ++pass) {
      double *u;
      const double *f;
      PetscCall(VecGetArray(U_, &u));
      PetscCall(VecGetArrayRead(F_, &f));
      for (int i = 0; i < n_; ++i) {
        const double dx = u[D * i] - cfg_.gravity_centre[0], dy = u[D * i + 1] - cfg_.gravity_centre[1];
        const double r = std::hypot(dx, dy);
        if (!(r > 0)) continue;
        const double ar = (f[D * n_ + D * i] * dx + f[D * n_ + D * i + 1] * dy) / r;
        const double vphi = std::sqrt(std::max(0.0, -ar * r));
        u[D * n_ + D * i] = -vphi * dy / r, u[D * n_ + D * i + 1] = vphi * dx / r;
      }
      PetscCall(VecRestoreArrayRead(F_, &f));
      PetscCall(VecRestoreArray(U_, &u));
      PetscCall(evaluate(U_, F_, t_));
    }
    PetscCall(unpack());
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode Simulation<D>::setup() {
  PetscFunctionBeginUser;
  wall_start_ = MPI_Wtime();
  if (!cfg_.restart.empty()) {
    PetscCall(restart_setup());
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  for (int a = 0; a < D; ++a)
    PetscCheck(box_.length[a] > 0 && std::isfinite(box_.length[a]), comm_, PETSC_ERR_USER,
               "the scene box has length %g along axis %d", box_.length[a], a);
  double hmax = 0;
  long long count = 0;
  PetscCall(count_scene(&hmax, &count));
  cell_hint_ = hmax;
  PetscCall(dom_.create(comm_, box_, D, cell_hint_, 1.1 * hmax * (1.0 + (size_ > 1 ? cfg_.halo_skin : 0.0))));
  // Pass 2: keep the particles this rank owns.
  std::vector<ParticleInit> mine;
  own_particles(&mine);
  PetscCall(check_particles(mine));
  if (scene_.distributed())
    for (ParticleInit &q : mine)
      for (int a = 0; a < D; ++a)
        if (box_.periodic(a) && q.x[a] >= box_.hi(a)) q.x[a] = box_.lo[a]; // x == L maps to 0
  long long nf = 0;
  for (const ParticleInit &p : mine) nf += p.fixed;
  PetscCallMPI(MPI_Allreduce(&nf, &n_fixed_, 1, MPI_LONG_LONG, MPI_SUM, comm_));
  PetscCall(register_fields());
  PetscCall(parts_.append(mine));
  PetscCall(init_module_state());
  PetscCall(parts_.global_size(&n_total_));
  PetscCheck(n_total_ == count, comm_, PETSC_ERR_PLIB,
             "lost particles while distributing the initial condition");
  hydro_.set_r_cut(1.1 * hmax);
  if (scene_.distributed() && size_ > 1) PetscCall(parts_.migrate(dom_));
  if (size_ > 1) { // start from a balanced decomposition
    PetscCall(balanced_domain());
    PetscCall(parts_.migrate(dom_));
  }
  PetscCall(parts_.sort_by_cell(dom_));
  PetscCall(Domain::imbalance(comm_, parts_.local_size(), &imbalance_));
  imbalance_max_ = imbalance_;
  t_ = 0;
  t_end_ = cfg_.t_end;
  body_ = cfg_.gravity != Gravity::None;
  PetscCall(create_state());
  PetscCall(VecDuplicate(U_, &F_));
  if (cfg_.ii) {
    ii_ = std::make_unique<IIRun<D>>(comm_, cfg_, hydro_, parts_);
    PetscCall(ii_->create(false));
  }
  PetscCall(evaluate(U_, F_, t_));
  PetscCall(warn_h_capped());
  PetscCall(initial_velocities());
  PetscCall(totals(&initial_));
  PetscCall(measure_tolerance_scales());
  dt_ = hydro_.stats().dt_cfl;
  wall_setup_ = MPI_Wtime() - wall_start_;
  time_rhs_ = 0; // the set-up evaluations are set-up time
  PetscFunctionReturn(PETSC_SUCCESS);
}

// State Vec layout, blocked: [x (D n) | v (D n) | u (n)].
template <int D> PetscErrorCode Simulation<D>::create_state() {
  PetscFunctionBeginUser;
  n_ = parts_.local_size();
  if (U_) PetscCall(VecDestroy(&U_));
  PetscCall(VecCreateMPI(comm_, state_size(), PETSC_DETERMINE, &U_));
  PetscCall(pack());
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode Simulation<D>::pack() {
  PetscFunctionBeginUser;
  double *u, *x, *v, *e;
  PetscCall(VecGetArray(U_, &u));
  PetscCall(parts_.get(field::coordinates, &x));
  PetscCall(parts_.get(field::velocity, &v));
  PetscCall(parts_.get(field::u, &e));
  std::copy(x, x + D * n_, u);
  std::copy(v, v + D * n_, u + D * n_);
  std::copy(e, e + n_, u + 2 * D * n_);
  PetscCall(parts_.restore(field::u, &e));
  PetscCall(parts_.restore(field::velocity, &v));
  PetscCall(parts_.restore(field::coordinates, &x));
  for (size_t k = 0; k < state_fields_.size(); ++k) {
    double *s;
    PetscCall(parts_.get(state_fields_[k].c_str(), &s));
    std::copy(s, s + n_, u + block(static_cast<int>(k)));
    PetscCall(parts_.restore(state_fields_[k].c_str(), &s));
  }
  PetscCall(VecRestoreArray(U_, &u));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode Simulation<D>::unpack() {
  PetscFunctionBeginUser;
  const double *u;
  double *x, *v, *e;
  PetscCall(VecGetArrayRead(U_, &u));
  PetscCall(parts_.get(field::coordinates, &x));
  PetscCall(parts_.get(field::velocity, &v));
  PetscCall(parts_.get(field::u, &e));
  std::copy(u, u + D * n_, x);
  std::copy(u + D * n_, u + 2 * D * n_, v);
  std::copy(u + 2 * D * n_, u + (2 * D + 1) * n_, e);
  PetscCall(parts_.restore(field::u, &e));
  PetscCall(parts_.restore(field::velocity, &v));
  PetscCall(parts_.restore(field::coordinates, &x));
  for (size_t k = 0; k < state_fields_.size(); ++k) {
    double *s;
    PetscCall(parts_.get(state_fields_[k].c_str(), &s));
    std::copy(u + block(static_cast<int>(k)), u + block(static_cast<int>(k)) + n_, s);
    PetscCall(parts_.restore(state_fields_[k].c_str(), &s));
  }
  PetscCall(VecRestoreArrayRead(U_, &u));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Recreates the DMDA with ownership ranges balanced by the particle counts per cell slab along
/// each axis (the swarm must hold the current positions); subdomains still hold the halo.
template <int D> PetscErrorCode Simulation<D>::balanced_domain() {
  PetscFunctionBeginUser;
  std::array<std::vector<double>, 3> hist;
  double *x;
  const int n = parts_.local_size();
  PetscCall(parts_.get(field::coordinates, &x));
  for (int a = 0; a < D; ++a) {
    std::vector<double> local(dom_.cells[a], 0.0);
    const double e = box_.length[a] / dom_.cells[a];
    for (int i = 0; i < n; ++i) {
      double y = x[D * i + a] - box_.lo[a];
      if (box_.periodic(a)) y -= box_.length[a] * std::floor(y / box_.length[a]);
      const int c = std::min(std::max(static_cast<int>(std::floor(y / e)), 0), dom_.cells[a] - 1);
      local[c] += 1.0;
    }
    hist[a].resize(local.size());
    PetscCallMPI(MPI_Allreduce(local.data(), hist[a].data(), static_cast<int>(local.size()), MPI_DOUBLE,
                               MPI_SUM, comm_));
  }
  PetscCall(parts_.restore(field::coordinates, &x));
  // Keep a margin over the current halo depth where the grid allows it; otherwise stay put.
  double depth = 1.2 * hydro_.halo_depth();
  if (!dom_.can_balance(depth)) depth = hydro_.halo_depth();
  if (!dom_.can_balance(depth)) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(dom_.create(comm_, box_, D, cell_hint_, depth, &hist));
  ++rebalances_;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Carries the state through a change of the local particle set: unpack, optionally migrate,
/// reorder by cell, repack, recreate the TS with t, dt and step (DESIGN §7), and hand the
/// cached end-of-step derivative of kdk over to the new TS.
template <int D> PetscErrorCode Simulation<D>::rebuild(bool migrate, bool rebalance) {
  PetscFunctionBeginUser;
  const double t0 = MPI_Wtime();
  bool valid = false;
  PetscCall(unpack());
  PetscCall(stash_kdk_cache(&valid)); // the kicked part of the cache travels with the particles
  if (rebalance) PetscCall(balanced_domain());
  if (migrate || rebalance) {
    const double tm0 = MPI_Wtime();
    PetscCall(parts_.migrate(dom_));
    time_migrate_ += MPI_Wtime() - tm0;
    ++migrations_;
    if (cfg_.check_counts) {
      PetscInt n;
      PetscCall(parts_.global_size(&n));
      PetscCheck(n == n_total_, comm_, PETSC_ERR_PLIB, "particle count changed in migration: %d -> %d",
                 static_cast<int>(n_total_), static_cast<int>(n));
    }
  }
  PetscCall(parts_.sort_by_cell(dom_));
  PetscCall(create_state());
  if (F_) PetscCall(VecDestroy(&F_));
  PetscCall(VecDuplicate(U_, &F_));
  PetscCall(create_integrator());
  if (valid && ts()) PetscCall(install_kdk_cache());
  time_rebuild_ += MPI_Wtime() - t0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

template class Simulation<1>;
template class Simulation<2>;
template class Simulation<3>;

} // namespace run_detail
} // namespace sph
