// Set-up: the scene's particles, the swarm fields, the state vector, the domain and its rebuilds.
#include "run/simulation_impl.hpp"

namespace sph {
namespace run_detail {

template <int D> PetscErrorCode RunSetup<D>::check_particles(const std::vector<ParticleInit> &p) {
  PetscFunctionBeginUser;
  long long bad = -1;
  const char *what = "";
  for (const ParticleInit &q : p) {
    bool ok =
        std::isfinite(q.m) && q.m > 0 && std::isfinite(q.u) && q.u >= 0 && std::isfinite(q.H) && q.H > 0;
    for (int a = 0; a < D; ++a) ok = ok && std::isfinite(q.x[a]) && std::isfinite(q.v[a]);
    for (int a = 0; a < D; ++a)
      if ((!r_.box.periodic(a) || scene_.distributed()) && (q.x[a] < r_.box.lo[a] || q.x[a] > r_.box.hi(a)))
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
template <int D> PetscErrorCode RunSetup<D>::register_fields() {
  PetscFunctionBeginUser;
  r_.state_fields.clear();
  std::vector<std::pair<std::string, int>> extra;
  const SwitchModule &sw = switch_module(cfg_.av_switch);
  if (sw.alpha_state) {
    extra.push_back({field::alpha, 1}), extra.push_back({field::alpha_dt, 1});
    r_.state_fields.push_back(field::alpha);
  }
  for (const SwitchModule::Field &f : module_fields(cfg_)) extra.push_back({f.name, f.components > 0 ? f.components : D});
  if (conduction_module(cfg_.ac_type).alpha_state) r_.state_fields.push_back(field::alpha_diff);
  if (cfg_.ii) extra.push_back({field::ii_velocity, D});
  if (cfg_.block_steps) extra.push_back({field::dt_block, 1});
  PetscCall(r_.parts.create(comm_, D, extra));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Initial values of the module state fields (alpha of the time-dependent switches, alpha_D).
template <int D> PetscErrorCode RunSetup<D>::init_module_state() {
  PetscFunctionBeginUser;
  {
    const int n = r_.parts.local_size();
    if (r_.parts.has(field::alpha)) {
      double *a;
      PetscCall(r_.parts.get(field::alpha, &a));
      std::fill(a, a + n, cfg_.av_alpha_initial);
      PetscCall(r_.parts.restore(field::alpha, &a));
    }
    if (r_.parts.has(field::alpha_diff)) {
      double *a;
      PetscCall(r_.parts.get(field::alpha_diff, &a));
      std::fill(a, a + n, cfg_.ac_alpha);
      PetscCall(r_.parts.restore(field::alpha_diff, &a));
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Pass 1 over the scene: the particle count and the largest support-radius guess, which sets the
/// background cells and the first halo depth.
template <int D> PetscErrorCode RunSetup<D>::count_scene(double *hmax, long long *count) {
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
    scene_.generate(cfg_, r_.box, [&](const ParticleInit &p) {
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
template <int D> void RunSetup<D>::own_particles(std::vector<ParticleInit> *mine) {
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
  scene_.generate(cfg_, r_.box, [&](const ParticleInit &p) {
    ParticleInit q = p;
    if (cfg_.h_max > 0) q.H = std::min(q.H, cfg_.h_max); // -sph_h_max bounds the first guess too
    if (scene_.boosts() && !q.fixed) // -scene_velocity: the bulk flow of a Galilean test
      for (int a = 0; a < D; ++a) q.v[a] += cfg_.scene_velocity[a];
    if (jitter > 0 && !q.fixed)
      for (int a = 0; a < D; ++a) {
        q.x[a] += jitter * uniform(q.id, a);
        if (!r_.box.periodic(a)) {
          if (q.x[a] < r_.box.lo[a]) q.x[a] = 2 * r_.box.lo[a] - q.x[a];
          if (q.x[a] > r_.box.hi(a)) q.x[a] = 2 * r_.box.hi(a) - q.x[a];
        } else if (scene_.distributed()) { // generated scenes are wrapped below
          if (q.x[a] < r_.box.lo[a]) q.x[a] += r_.box.length[a];
          if (q.x[a] >= r_.box.hi(a)) q.x[a] -= r_.box.length[a];
        }
      }
    if (!scene_.distributed())
      for (int a = 0; a < D; ++a)
        if (r_.box.periodic(a)) {
          double y = std::fmod(q.x[a] - r_.box.lo[a], r_.box.length[a]);
          if (y < 0) y += r_.box.length[a];
          q.x[a] = r_.box.lo[a] + y;
        }
    if (scene_.distributed() || r_.dom.owner(q.x) == rank_) mine->push_back(q);
  });
}

/// -sph_h_max below what the initial state needs leaves particles short of their neighbours (their
/// density from fewer, the step set by the capped H): said once, as the bound may be meant for a few
/// outliers of an IC file.
template <int D> PetscErrorCode RunSetup<D>::warn_h_capped() {
  PetscFunctionBeginUser;
  long long capped = r_.hydro.stats().h_capped, all;
  PetscCallMPI(MPI_Allreduce(&capped, &all, 1, MPI_LONG_LONG, MPI_SUM, comm_));
  if (all > 0)
    PetscCall(
        PetscPrintf(comm_,
                    "sph: warning: -sph_h_max %g holds %lld of %lld particles of the initial state below "
                    "their neighbour target\n",
                    cfg_.h_max, all, static_cast<long long>(r_.n_total)));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Velocities the initial state derives: the velocity separation's particle velocities, and the
/// rotation equilibrium of a disc in a point-mass potential.
template <int D> PetscErrorCode RunSetup<D>::initial_velocities() {
  PetscFunctionBeginUser;
  if (cfg_.ii) {
    // The scene's velocities are the fluid velocity u: the particle velocities V follow from the
    // solve at the converged support radii (filter form: V for the first drift and the snapshot;
    // mass-matrix form: V becomes the state, whose smoothing S V is then close to u).
    PetscCall(r_.ii->drift({r_.step, r_.t}, r_.n, r_.U, nullptr, 0));
    if (cfg_.ii_thermal_particle && !cfg_.ii_mass_matrix) PetscCall(r_.rhs->evaluate(r_.U, r_.F, r_.t)); // du/dt with V
    if (cfg_.ii_mass_matrix) {
      double *u, *V;
      PetscCall(VecGetArray(r_.U, &u));
      PetscCall(r_.parts.get(field::ii_velocity, &V));
      std::copy(V, V + D * r_.n, u + D * r_.n);
      PetscCall(r_.parts.restore(field::ii_velocity, &V));
      PetscCall(VecRestoreArray(r_.U, &u));
      PetscCall(r_.rhs->evaluate(r_.U, r_.F, r_.t));
    }
    PetscCall(unpack());
  }
  if (D == 2 && cfg_.gravity == Gravity::Point && scene_.rotation_equilibrium() &&
      cfg_.rotation_equilibrium) {
    // v_phi from the measured radial acceleration (twice: the viscosity sees the new velocities).
    for (int pass = 0; pass < 2; ++pass) {
      double *u;
      const double *f;
      PetscCall(VecGetArray(r_.U, &u));
      PetscCall(VecGetArrayRead(r_.F, &f));
      for (int i = 0; i < r_.n; ++i) {
        const double dx = u[D * i] - cfg_.gravity_centre[0], dy = u[D * i + 1] - cfg_.gravity_centre[1];
        const double r = std::hypot(dx, dy);
        if (!(r > 0)) continue;
        const double ar = (f[D * r_.n + D * i] * dx + f[D * r_.n + D * i + 1] * dy) / r;
        const double vphi = std::sqrt(std::max(0.0, -ar * r));
        u[D * r_.n + D * i] = -vphi * dy / r, u[D * r_.n + D * i + 1] = vphi * dx / r;
      }
      PetscCall(VecRestoreArrayRead(r_.F, &f));
      PetscCall(VecRestoreArray(r_.U, &u));
      PetscCall(r_.rhs->evaluate(r_.U, r_.F, r_.t));
    }
    PetscCall(unpack());
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode RunSetup<D>::setup() {
  PetscFunctionBeginUser;
  r_.wall_start = MPI_Wtime();
  if (!cfg_.restart.empty()) {
    PetscCall(r_.restart->restart_setup());
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  for (int a = 0; a < D; ++a)
    PetscCheck(r_.box.length[a] > 0 && std::isfinite(r_.box.length[a]), comm_, PETSC_ERR_USER,
               "the scene box has length %g along axis %d", r_.box.length[a], a);
  double hmax = 0;
  long long count = 0;
  PetscCall(count_scene(&hmax, &count));
  r_.cell_hint = hmax;
  PetscCall(r_.dom.create(comm_, r_.box, D, r_.cell_hint, 1.1 * hmax * (1.0 + (size_ > 1 ? cfg_.halo_skin : 0.0))));
  // Pass 2: keep the particles this rank owns.
  std::vector<ParticleInit> mine;
  own_particles(&mine);
  PetscCall(check_particles(mine));
  if (scene_.distributed())
    for (ParticleInit &q : mine)
      for (int a = 0; a < D; ++a)
        if (r_.box.periodic(a) && q.x[a] >= r_.box.hi(a)) q.x[a] = r_.box.lo[a]; // x == L maps to 0
  long long nf = 0;
  for (const ParticleInit &p : mine) nf += p.fixed;
  PetscCallMPI(MPI_Allreduce(&nf, &r_.n_fixed, 1, MPI_LONG_LONG, MPI_SUM, comm_));
  PetscCall(register_fields());
  PetscCall(r_.parts.append(mine));
  PetscCall(init_module_state());
  PetscCall(r_.parts.global_size(&r_.n_total));
  PetscCheck(r_.n_total == count, comm_, PETSC_ERR_PLIB,
             "lost particles while distributing the initial condition");
  r_.hydro.set_r_cut(1.1 * hmax);
  if (scene_.distributed() && size_ > 1) PetscCall(r_.parts.migrate(r_.dom));
  if (size_ > 1) { // start from a balanced decomposition
    PetscCall(balanced_domain());
    PetscCall(r_.parts.migrate(r_.dom));
  }
  PetscCall(r_.parts.sort_by_cell(r_.dom));
  PetscCall(Domain::imbalance(comm_, r_.parts.local_size(), &r_.imbalance));
  r_.imbalance_max = r_.imbalance;
  r_.t = 0;
  r_.t_end = cfg_.t_end;
  r_.body = cfg_.gravity != Gravity::None;
  PetscCall(create_state());
  PetscCall(VecDuplicate(r_.U, &r_.F));
  if (cfg_.ii) {
    r_.ii = std::make_unique<IIRun<D>>(comm_, cfg_, r_.hydro, r_.parts);
    PetscCall(r_.ii->create(false));
  }
  PetscCall(r_.rhs->evaluate(r_.U, r_.F, r_.t));
  PetscCall(warn_h_capped());
  PetscCall(initial_velocities());
  PetscCall(r_.rhs->totals(&r_.initial));
  PetscCall(r_.sim->measure_tolerance_scales());
  r_.dt = r_.hydro.stats().dt_cfl;
  r_.wall_setup = MPI_Wtime() - r_.wall_start;
  r_.time_rhs = 0; // the set-up evaluations are set-up time
  PetscFunctionReturn(PETSC_SUCCESS);
}

// State Vec layout, blocked: [x (D n) | v (D n) | u (n)].
template <int D> PetscErrorCode RunSetup<D>::create_state() {
  PetscFunctionBeginUser;
  r_.n = r_.parts.local_size();
  if (r_.U) PetscCall(VecDestroy(&r_.U));
  PetscCall(VecCreateMPI(comm_, r_.state_size(), PETSC_DETERMINE, &r_.U));
  PetscCall(pack());
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode RunSetup<D>::pack() {
  PetscFunctionBeginUser;
  double *u, *x, *v, *e;
  PetscCall(VecGetArray(r_.U, &u));
  PetscCall(r_.parts.get(field::coordinates, &x));
  PetscCall(r_.parts.get(field::velocity, &v));
  PetscCall(r_.parts.get(field::u, &e));
  std::copy(x, x + D * r_.n, u);
  std::copy(v, v + D * r_.n, u + D * r_.n);
  std::copy(e, e + r_.n, u + 2 * D * r_.n);
  PetscCall(r_.parts.restore(field::u, &e));
  PetscCall(r_.parts.restore(field::velocity, &v));
  PetscCall(r_.parts.restore(field::coordinates, &x));
  for (size_t k = 0; k < r_.state_fields.size(); ++k) {
    double *s;
    PetscCall(r_.parts.get(r_.state_fields[k].c_str(), &s));
    std::copy(s, s + r_.n, u + r_.block(static_cast<int>(k)));
    PetscCall(r_.parts.restore(r_.state_fields[k].c_str(), &s));
  }
  PetscCall(VecRestoreArray(r_.U, &u));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode RunSetup<D>::unpack() {
  PetscFunctionBeginUser;
  const double *u;
  double *x, *v, *e;
  PetscCall(VecGetArrayRead(r_.U, &u));
  PetscCall(r_.parts.get(field::coordinates, &x));
  PetscCall(r_.parts.get(field::velocity, &v));
  PetscCall(r_.parts.get(field::u, &e));
  std::copy(u, u + D * r_.n, x);
  std::copy(u + D * r_.n, u + 2 * D * r_.n, v);
  std::copy(u + 2 * D * r_.n, u + (2 * D + 1) * r_.n, e);
  PetscCall(r_.parts.restore(field::u, &e));
  PetscCall(r_.parts.restore(field::velocity, &v));
  PetscCall(r_.parts.restore(field::coordinates, &x));
  for (size_t k = 0; k < r_.state_fields.size(); ++k) {
    double *s;
    PetscCall(r_.parts.get(r_.state_fields[k].c_str(), &s));
    std::copy(u + r_.block(static_cast<int>(k)), u + r_.block(static_cast<int>(k)) + r_.n, s);
    PetscCall(r_.parts.restore(r_.state_fields[k].c_str(), &s));
  }
  PetscCall(VecRestoreArrayRead(r_.U, &u));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Recreates the DMDA with ownership ranges balanced by the particle counts per cell slab along
/// each axis (the swarm must hold the current positions); subdomains still hold the halo.
template <int D> PetscErrorCode RunSetup<D>::balanced_domain() {
  PetscFunctionBeginUser;
  std::array<std::vector<double>, 3> hist;
  double *x;
  const int n = r_.parts.local_size();
  PetscCall(r_.parts.get(field::coordinates, &x));
  for (int a = 0; a < D; ++a) {
    std::vector<double> local(r_.dom.cells[a], 0.0);
    const double e = r_.box.length[a] / r_.dom.cells[a];
    for (int i = 0; i < n; ++i) {
      double y = x[D * i + a] - r_.box.lo[a];
      if (r_.box.periodic(a)) y -= r_.box.length[a] * std::floor(y / r_.box.length[a]);
      const int c = std::min(std::max(static_cast<int>(std::floor(y / e)), 0), r_.dom.cells[a] - 1);
      local[c] += 1.0;
    }
    hist[a].resize(local.size());
    PetscCallMPI(MPI_Allreduce(local.data(), hist[a].data(), static_cast<int>(local.size()), MPI_DOUBLE,
                               MPI_SUM, comm_));
  }
  PetscCall(r_.parts.restore(field::coordinates, &x));
  // Keep a margin over the current halo depth where the grid allows it; otherwise stay put.
  double depth = 1.2 * r_.hydro.halo_depth();
  if (!r_.dom.can_balance(depth)) depth = r_.hydro.halo_depth();
  if (!r_.dom.can_balance(depth)) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(r_.dom.create(comm_, r_.box, D, r_.cell_hint, depth, &hist));
  ++r_.rebalances;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Carries the state through a change of the local particle set: unpack, optionally migrate,
/// reorder by cell, repack, recreate the TS with t, dt and step (DESIGN §7), and hand the
/// cached end-of-step derivative of kdk over to the new TS.
template <int D> PetscErrorCode RunSetup<D>::rebuild(bool migrate, bool rebalance) {
  PetscFunctionBeginUser;
  const double t0 = MPI_Wtime();
  bool valid = false;
  PetscCall(unpack());
  PetscCall(r_.restart->stash_kdk_cache(&valid)); // the kicked part of the cache travels with the particles
  if (rebalance) PetscCall(balanced_domain());
  if (migrate || rebalance) {
    const double tm0 = MPI_Wtime();
    PetscCall(r_.parts.migrate(r_.dom));
    r_.time_migrate += MPI_Wtime() - tm0;
    ++r_.migrations;
    if (cfg_.check_counts) {
      PetscInt n;
      PetscCall(r_.parts.global_size(&n));
      PetscCheck(n == r_.n_total, comm_, PETSC_ERR_PLIB, "particle count changed in migration: %d -> %d",
                 static_cast<int>(r_.n_total), static_cast<int>(n));
    }
  }
  PetscCall(r_.parts.sort_by_cell(r_.dom));
  PetscCall(create_state());
  if (r_.F) PetscCall(VecDestroy(&r_.F));
  PetscCall(VecDuplicate(r_.U, &r_.F));
  PetscCall(r_.sim->create_integrator());
  if (valid && r_.ts()) PetscCall(r_.restart->install_kdk_cache());
  r_.time_rebuild += MPI_Wtime() - t0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

template class RunSetup<1>;
template class RunSetup<2>;
template class RunSetup<3>;

} // namespace run_detail
} // namespace sph
