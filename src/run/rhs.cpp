// The right-hand side dU/dt = F(t, U): hydrodynamics, external gravity, switches; totals.
#include "run/simulation_impl.hpp"

#include <limits>

namespace sph {
namespace run_detail {

template <int D>
void RhsDriver<D>::body_force(const double *x, double *acc, const double *H, double *dt_bound, double *dt_each) const {
  const double gk = kernel_info(cfg_.kernel).gamma_K[D - 1];
  double dt = std::numeric_limits<double>::infinity();
  const GravityModule &g = gravity_module(cfg_.gravity);
  for (int i = 0; i < r_.n; ++i) {
    double *a = acc + D * i, a2 = 0;
    const double len = g.accelerate(cfg_, D, x + D * i, a, H[i] / gk); // the force criterion's length
    for (int k = 0; k < D; ++k) a2 += a[k] * a[k];
    if (cfg_.cfl_force > 0 && a2 > 0) {
      const double d = cfg_.cfl_force * std::sqrt(len / std::sqrt(a2));
      dt = std::min(dt, d);
      if (dt_each) dt_each[i] = std::min(dt_each[i], d);
    }
  }
  *dt_bound = dt;
}

template <int D> double RhsDriver<D>::potential(const double *x) const {
  return gravity_module(cfg_.gravity).potential(cfg_, D, x);
}

/// The implicit part of an IMEX split: the external gravity alone, no hydro evaluation.
template <int D> PetscErrorCode RhsDriver<D>::implicit_gravity(Vec U, Vec F) {
  PetscFunctionBeginUser;
  const double *u, *H;
  double *f, *fx, dt;
  PetscCall(VecGetArrayRead(U, &u));
  PetscCall(VecGetArray(F, &f));
  PetscCall(VecSet(F, 0.0));
  PetscCall(r_.parts.get(field::H, const_cast<double **>(&H)));
  PetscCall(r_.parts.get(field::fixed, &fx));
  body_force(u, f + D * r_.n, H, &dt);
  for (int i = 0; i < r_.n; ++i)
    if (fx[i] != 0.0)
      for (int a = 0; a < D; ++a) f[D * r_.n + D * i + a] = 0.0;
  PetscCall(r_.parts.restore(field::fixed, &fx));
  PetscCall(r_.parts.restore(field::H, const_cast<double **>(&H)));
  PetscCall(VecRestoreArray(F, &f));
  PetscCall(VecRestoreArrayRead(U, &u));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Predicts H from the last evaluation's compression rate before the density pass (-sph_h_predict).
template <int D> PetscErrorCode RhsDriver<D>::predict_support_radii(double t, double *H, const double *div) {
  PetscFunctionBeginUser;
  // Predict the support radius from the last evaluation's compression rate (-sph_h_predict). The
  // number-density relation (rho ~ H^-d, d ln rho/dt = -div v) gives dH/dt = +H div(v) / d, the
  // default. `reversed` (dH/dt = -H div(v) / d, the sign this code used first) is kept to measure what a
  // poor guess costs: far more particles fail the density pass's Newton check and take the robust path
  // (timing.density_redo_fraction; docs/results.md). The guess only starts the check: every accepted
  // H meets -sph_h_tolerance either way.
  // The rate is taken at the middle of the interval, extrapolated from the last two evaluations.
  // Each particle over its own interval: the run's last two evaluations, or (block time steps) an active
  // particle's current and previous steps.
  const bool block = act_.active != nullptr;
  const double dt_all = t - r_.t_last_eval, span_all = r_.t_last_eval - r_.t_prev_eval;
  if (block || dt_all != 0) {
    double *divp;
    PetscCall(r_.parts.get(field::div_v_prev, &divp));
    const double sign = cfg_.h_predict == HPredict::Reversed        ? -1.0
                        : cfg_.h_predict == HPredict::NumberDensity ? 1.0
                                                                    : 0.0;
    for (int i = 0; i < r_.n; ++i) {
      const double dt_pred = block ? act_.since[i] : dt_all, span = block ? act_.before[i] : span_all;
      if ((block && !act_.active[i]) || dt_pred == 0) continue;
      const double slope = span > 0 ? 0.5 * dt_pred / span : 0.0;
      const double rate = div[i] + slope * (div[i] - divp[i]);
      if (sign != 0) H[i] *= std::exp(std::min(0.2, std::max(-0.2, sign * rate * dt_pred / D)));
      divp[i] = div[i];
    }
    PetscCall(r_.parts.restore(field::div_v_prev, &divp));
    if (!block) r_.t_prev_eval = r_.t_last_eval, r_.t_last_eval = t;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Boundary (fixed) particles: no motion, no heating, no module rates.
template <int D> PetscErrorCode RhsDriver<D>::hold_fixed(double *f, const HydroOutput &out) {
  PetscFunctionBeginUser;
  double *fx;
  PetscCall(r_.parts.get(field::fixed, &fx));
  for (int i = 0; i < r_.n; ++i)
    if (fx[i] != 0.0) {
      for (int a = 0; a < D; ++a) f[D * i + a] = 0.0, out.accel[D * i + a] = 0.0;
      out.dudt[i] = 0.0;
      for (size_t k = 0; k < r_.state_fields.size(); ++k) f[r_.block(static_cast<int>(k)) + i] = 0.0;
    }
  PetscCall(r_.parts.restore(field::fixed, &fx));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode RhsDriver<D>::measure_disorder() {
  PetscFunctionBeginUser;
  std::vector<double> e0;
  r_.hydro.e0_errors(e0);
  double *fx = nullptr, s[2] = {0, 0};
  if (r_.n_fixed > 0) PetscCall(r_.parts.get(field::fixed, &fx));
  for (int i = 0; i < r_.n; ++i) // this evaluation's particles, in the state's order
    if (!fx || fx[i] == 0.0) s[0] += e0[i] * e0[i], s[1] += 1;
  if (fx) PetscCall(r_.parts.restore(field::fixed, &fx));
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, s, 2, MPI_DOUBLE, MPI_SUM, comm_));
  r_.disorder_e0 = s[1] > 0 ? std::sqrt(s[0] / s[1]) : 0.0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode RhsDriver<D>::evaluate(Vec U, Vec F, double t, int part) {
  PetscFunctionBeginUser;
  if (part == 2) { // IMEX implicit part: the external gravity alone
    PetscCall(implicit_gravity(U, F));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  const double t0 = MPI_Wtime();
  const double *u;
  double *f, *m, *H, *rho, *P, *c, *gradh, *div, *curl, *vsig, *bal, *ngb;
  PetscCall(VecGetArrayRead(U, &u));
  if (!act_.active) { // a stage state with a non-finite position or velocity (its cell would be undefined;
    // kdk_block's predicted states come from the state each step checks)
    long long bad;
    double ubad;
    PetscCall(r_.stops->first_bad_particle(u, false, &bad, &ubad));
    if (bad >= 0) {
      PetscCall(VecRestoreArrayRead(U, &u));
      PetscCall(r_.stops->stop_nonfinite(bad, t));
    }
  }
  PetscCall(VecGetArray(F, &f));
  PetscCall(r_.parts.get(field::mass, &m));
  PetscCall(r_.parts.get(field::H, &H));
  PetscCall(r_.parts.get(field::rho, &rho));
  PetscCall(r_.parts.get(field::pressure, &P));
  PetscCall(r_.parts.get(field::sound_speed, &c));
  PetscCall(r_.parts.get(field::gradh, &gradh));
  PetscCall(r_.parts.get(field::div_v, &div));
  PetscCall(r_.parts.get(field::curl_v, &curl));
  PetscCall(r_.parts.get(field::v_signal, &vsig));
  PetscCall(r_.parts.get(field::balsara, &bal));
  PetscCall(r_.parts.get(field::neighbours, &ngb));
  PetscCall(predict_support_radii(t, H, div));
  HydroState in;
  in.n = r_.n;
  in.x = u;
  in.v = u + D * r_.n;
  in.u = u + 2 * D * r_.n;
  in.m = m;
  in.H = H;
  in.active = act_.active, in.since = act_.since;
  HydroOutput out;
  out.dt_particle = act_.dt_own;
  out.accel = f + D * r_.n;
  out.dudt = f + 2 * D * r_.n;
  out.rho = rho, out.P = P, out.c = c, out.gradh = gradh, out.div_v = div, out.curl_v = curl;
  out.v_signal = vsig, out.balsara = bal, out.neighbours = ngb;
  // Module fields: state blocks of the Vec and per-particle outputs in the swarm.
  const int ia = alpha_is_state(cfg_.av_switch) ? 0 : -1;
  const int iad = conduction_module(cfg_.ac_type).alpha_state ? (ia + 1) : -1;
  if (ia >= 0) in.alpha = u + r_.block(ia);
  if (iad >= 0) in.alpha_diff = u + r_.block(iad);
  std::vector<std::pair<const char *, double *>> mods;
  auto module_field = [&](const char *name, double **dst) -> PetscErrorCode {
    PetscFunctionBeginUser;
    if (r_.parts.has(name)) {
      PetscCall(r_.parts.get(name, dst));
      mods.push_back({name, *dst});
    }
    PetscFunctionReturn(PETSC_SUCCESS);
  };
  double *acc_prev = nullptr;
  PetscCall(module_field(field::accel_prev, &acc_prev)); // Cullen-Dehnen: the last evaluation's accelerations
  in.accel_prev = acc_prev;
  PetscCall(module_field(field::alpha_loc, &out.alpha_loc));
  PetscCall(module_field(field::vsig_cd, &out.vsig_cd));
  PetscCall(module_field(field::comp_indicator, &out.comp_indicator));
  PetscCall(module_field(field::comp_mach, &out.comp_mach));
  PetscCall(module_field(field::laplace_u, &out.laplace_u));
  PetscCall(module_field(field::alpha_max_ngb, &out.alpha_max_ngb));
  PetscCall(module_field(field::energy_density, &out.energy_density));
  std::copy(u + D * r_.n, u + 2 * D * r_.n, f); // dx/dt = v
  // Imaeda-Inutsuka: filter form outside kdk, dx/dt = V from the regularised solve S V ~ u; mass-matrix
  // form, the hydrodynamics sees the fluid velocity u = S V of the particle velocities V.
  const bool ii_here = cfg_.ii && r_.ii && part != 2;
  double *ii_field = nullptr;
  if (ii_here) PetscCall(module_field(field::ii_velocity, &ii_field));
  if (ii_here && !cfg_.ii_mass_matrix && r_.ii_in_rhs) {
    PetscCall(r_.ii->solve({r_.step, r_.t}, r_.n, u, u + D * r_.n, u + 2 * D * r_.n, m, H, c, div, curl, ii_field));
    std::copy(ii_field, ii_field + D * r_.n, f);
  }
  if (ii_here && cfg_.ii_mass_matrix) {
    HydroState s;
    s.n = r_.n, s.x = u, s.v = u + D * r_.n, s.u = u + 2 * D * r_.n, s.m = m, s.H = H;
    PetscCall(r_.ii->solver().setup_smoothing(s)); // u = S V at the step's old radii; the solve below sets up at the new
    PetscCall(r_.ii->solver().smooth(u + D * r_.n, ii_field));
    in.v = ii_field;
  }
  // -ii_thermal particle: the energy equation's compression work along the particle paths V (the
  // state velocities in the mass-matrix form; the last solve's V in the filter form).
  if (ii_here && cfg_.ii_thermal_particle) in.particle_v = cfg_.ii_mass_matrix ? u + D * r_.n : ii_field;
  PetscErrorCode ierr = r_.hydro.evaluate(in, out);
  if (!ierr) {
    // State blocks: Morris-Monaghan alpha is integrated as an ODE; the other switches and the
    // SPHENIX alpha_D are updated once per step (update_switches), so their rates are zero here.
    for (size_t k = 0; k < r_.state_fields.size(); ++k)
      std::fill(f + r_.block(static_cast<int>(k)), f + r_.block(static_cast<int>(k)) + r_.n, 0.0);
    if (const auto rate = switch_module(cfg_.av_switch).rate)
      for (int i = 0; i < r_.n; ++i) f[r_.block(ia) + i] = rate(u[r_.block(ia) + i], div[i], c[i], H[i], cfg_);
  }
  if (!ierr && r_.body) { // external gravity (not in the explicit part of an IMEX split)
    if (part == 0)
      body_force(u, out.accel, H, &r_.dt_body, act_.dt_own);
    else {
      std::vector<double> tmp(out.accel, out.accel + D * r_.n);
      body_force(u, tmp.data(), H, &r_.dt_body);
      if (acc_prev) std::copy(tmp.begin(), tmp.end(), acc_prev);
    }
    PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &r_.dt_body, 1, MPI_DOUBLE, MPI_MIN, comm_));
  }
  if (!ierr && cfg_.relaxing()) // glass relaxation at fixed u (scripts/make_glass), damped or by FIRE
    for (int i = 0; i < r_.n; ++i) {
      if (cfg_.relax_damping > 0)
        for (int a = 0; a < D; ++a) out.accel[D * i + a] -= u[D * r_.n + D * i + a] / cfg_.relax_damping;
      out.dudt[i] = 0.0;
    }
  if (!ierr && ii_here && cfg_.ii_mass_matrix) { // dV/dt = A with S A ~ a (the previous A as guess)
    std::vector<double> a(out.accel, out.accel + D * r_.n);
    PetscCall(r_.ii->solve({r_.step, r_.t}, r_.n, u, a.data(), u + 2 * D * r_.n, m, H, c, div, curl, out.accel));
  }
  // Cullen-Dehnen's d(div v)/dt uses the divergence of the total acceleration (body forces too).
  if (!ierr && acc_prev && !(r_.body && part != 0)) std::copy(out.accel, out.accel + D * r_.n, acc_prev);
  for (auto it = mods.rbegin(); it != mods.rend(); ++it) PetscCall(r_.parts.restore(it->first, &it->second));
  if (!ierr && r_.n_fixed > 0) PetscCall(hold_fixed(f, out)); // boundary particles: no motion, no heating
  if (!ierr && r_.want_disorder && part != 2) PetscCall(measure_disorder());
  PetscCall(r_.parts.restore(field::neighbours, &ngb));
  PetscCall(r_.parts.restore(field::balsara, &bal));
  PetscCall(r_.parts.restore(field::v_signal, &vsig));
  PetscCall(r_.parts.restore(field::curl_v, &curl));
  PetscCall(r_.parts.restore(field::div_v, &div));
  PetscCall(r_.parts.restore(field::gradh, &gradh));
  PetscCall(r_.parts.restore(field::sound_speed, &c));
  PetscCall(r_.parts.restore(field::pressure, &P));
  PetscCall(r_.parts.restore(field::rho, &rho));
  PetscCall(r_.parts.restore(field::H, &H));
  PetscCall(r_.parts.restore(field::mass, &m));
  PetscCall(VecRestoreArray(F, &f));
  PetscCall(VecRestoreArrayRead(U, &u));
  PetscCall(ierr);
  ++r_.rhs_evals;
  r_.redo_total += r_.hydro.stats().density_redo;
  r_.density_total += act_.active ? std::count_if(act_.active, act_.active + r_.n, [](char a) { return a != 0; }) : r_.n;
  r_.time_rhs += MPI_Wtime() - t0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D>
PetscErrorCode RhsDriver<D>::evaluate_active(Vec W, Vec F, double t, const char *active, const double *since,
                                             const double *before, double *dt_own) {
  PetscFunctionBeginUser;
  act_ = {active, since, before, dt_own};
  const PetscErrorCode ierr = cfg_.test_block_frame ? check_block_frame(W, F, t) : evaluate(W, F, t);
  act_ = {};
  PetscCall(ierr);
  if (cfg_.ts_fixed_dt > 0)
    for (int i = 0; i < r_.n; ++i) dt_own[i] = cfg_.ts_fixed_dt;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// -test_block_frame: the evaluation of act_ with every particle in the frame and with the selected
/// ones, from the same support radii; the largest difference of the active accelerations relative to
/// the largest of them into r_.block_frame_error.
template <int D> PetscErrorCode RhsDriver<D>::check_block_frame(Vec W, Vec F, double t) {
  PetscFunctionBeginUser;
  std::vector<std::vector<double>> saved(2);
  const char *keep[2] = {field::H, field::div_v_prev}; // what an evaluation changes in its input
  for (int k = 0; k < 2; ++k) {
    double *p;
    PetscCall(r_.parts.get(keep[k], &p));
    saved[k].assign(p, p + r_.n);
    PetscCall(r_.parts.restore(keep[k], &p));
  }
  r_.hydro.set_frame_everything(true);
  PetscErrorCode ierr = evaluate(W, F, t);
  r_.hydro.set_frame_everything(false);
  PetscCall(ierr);
  Vec all;
  PetscCall(VecDuplicate(F, &all));
  PetscCall(VecCopy(F, all));
  for (int k = 0; k < 2; ++k) {
    double *p;
    PetscCall(r_.parts.get(keep[k], &p));
    std::copy(saved[k].begin(), saved[k].end(), p);
    PetscCall(r_.parts.restore(keep[k], &p));
  }
  PetscCall(evaluate(W, F, t)); // the caller's evaluation, with the selection
  const double *a, *b;
  double d[2] = {0, 0};
  PetscCall(VecGetArrayRead(F, &a));
  PetscCall(VecGetArrayRead(all, &b));
  for (int i = 0; i < r_.n; ++i)
    for (int e = D * r_.n + D * i; act_.active[i] && e < D * r_.n + D * (i + 1); ++e)
      d[0] = std::max(d[0], std::fabs(a[e] - b[e])), d[1] = std::max(d[1], std::fabs(b[e]));
  PetscCall(VecRestoreArrayRead(all, &b));
  PetscCall(VecRestoreArrayRead(F, &a));
  PetscCall(VecDestroy(&all));
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, d, 2, MPI_DOUBLE, MPI_MAX, comm_));
  if (d[1] > 0) r_.block_frame_error = std::max(r_.block_frame_error, d[0] / d[1]);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Once per step: the switch's own update (Cullen-Dehnen, SPHENIX, compression: switch_module) and
/// the conduction's (SPHENIX's alpha_D: conduction_module), from the last evaluation's indicators
/// (METHODS §4.5-4.7, §4.9).
template <int D> PetscErrorCode RhsDriver<D>::update_switches(double dt) {
  PetscFunctionBeginUser;
  const SwitchModule &sw = switch_module(cfg_.av_switch);
  const ConductionModule &cm = conduction_module(cfg_.ac_type);
  if ((!sw.update && !cm.update) || dt <= 0) PetscFunctionReturn(PETSC_SUCCESS);
  double *u, *H, *c, *div, *curl, *vsig, *fx;
  PetscCall(VecGetArray(r_.U, &u));
  PetscCall(r_.parts.get(field::H, &H));
  PetscCall(r_.parts.get(field::sound_speed, &c));
  PetscCall(r_.parts.get(field::div_v, &div));
  PetscCall(r_.parts.get(field::curl_v, &curl));
  PetscCall(r_.parts.get(field::v_signal, &vsig));
  PetscCall(r_.parts.get(field::fixed, &fx));
  double *alpha = sw.alpha_state ? u + r_.block(0) : nullptr;
  if (sw.update) {
    SwitchStep s;
    s.n = r_.n, s.dim = D, s.dt = dt, s.cfg = &cfg_;
    s.H = H, s.c = c, s.div = div, s.curl = curl, s.vsig = vsig, s.alpha = alpha, s.parts = &r_.parts;
    PetscCall(sw.update(s));
  }
  if (cm.update) {
    ConductionStep s;
    s.n = r_.n, s.dt = dt, s.cfg = &cfg_, s.H = H, s.u = u + 2 * D * r_.n, s.vsig = vsig;
    s.alpha_D = cm.alpha_state ? u + r_.block(alpha ? 1 : 0) : nullptr, s.parts = &r_.parts;
    PetscCall(cm.update(s));
  }
  for (int i = 0; i < r_.n && alpha; ++i)
    if (fx[i] != 0.0) alpha[i] = cfg_.av_alpha_min;
  PetscCall(r_.parts.restore(field::fixed, &fx));
  PetscCall(r_.parts.restore(field::v_signal, &vsig));
  PetscCall(r_.parts.restore(field::curl_v, &curl));
  PetscCall(r_.parts.restore(field::div_v, &div));
  PetscCall(r_.parts.restore(field::sound_speed, &c));
  PetscCall(r_.parts.restore(field::H, &H));
  PetscCall(VecRestoreArray(r_.U, &u));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode RhsDriver<D>::inject_nan(long long id) {
  PetscFunctionBeginUser;
  std::int64_t *ids;
  double *u;
  PetscCall(r_.parts.get_ids(&ids));
  PetscCall(VecGetArray(r_.U, &u));
  for (int i = 0; i < r_.n; ++i)
    if (ids[i] == id) u[2 * D * r_.n + i] = std::numeric_limits<double>::quiet_NaN();
  PetscCall(VecRestoreArray(r_.U, &u));
  PetscCall(r_.parts.restore_ids(&ids));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Wraps periodic coordinates and reflects particles that crossed a wall; reports whether any
/// particle left this rank's subdomain (collective).
template <int D>
PetscErrorCode RhsDriver<D>::post_step(bool wrap_periodic, bool *need_migrate, bool *changed) {
  PetscFunctionBeginUser;
  double *u;
  PetscCall(VecGetArray(r_.U, &u));
  // u <= 0 (or NaN), or a non-finite position or velocity, after a step: stop with a diagnostic snapshot
  // naming the particle.
  long long gbad;
  double gu2;
  PetscCall(r_.stops->first_bad_particle(u, true, &gbad, &gu2));
  if (gbad >= 0) {
    PetscCall(VecRestoreArray(r_.U, &u));
    if (gu2 > 0) PetscCall(r_.stops->stop_nonfinite(gbad, r_.t)); // u is fine: the position or velocity is not
    PetscCall(r_.stops->stop_with_snapshot("particle id %lld reached u = %g (%s) at t = %g (step %lld): %s", gbad, gu2,
                                           std::isnan(gu2) ? "not a number" : "<= 0", r_.t, r_.step,
                                           r_.stops->remedy().c_str()));
  }
  int out = 0, moved = 0;
  const double skin = r_.hydro.skin();
  for (int i = 0; i < r_.n; ++i) {
    double *x = u + D * i, *v = u + D * r_.n + D * i;
    for (int a = 0; a < D; ++a) {
      if (r_.box.periodic(a)) {
        const double L = r_.box.length[a];
        if (wrap_periodic && (x[a] < r_.box.lo[a] || x[a] >= r_.box.hi(a))) {
          moved = 1;
          double y = std::fmod(x[a] - r_.box.lo[a], L);
          if (y < 0) y += L;
          if (y >= L) y = 0;
          x[a] = r_.box.lo[a] + y;
        }
      } else if (r_.box.mirror(a) && (x[a] < r_.box.lo[a] || x[a] > r_.box.hi(a))) {
        x[a] = x[a] < r_.box.lo[a] ? 2 * r_.box.lo[a] - x[a] : 2 * r_.box.hi(a) - x[a];
        v[a] = -v[a];
        moved = 1;
      }
      if (x[a] < r_.dom.lo[a] - skin || x[a] >= r_.dom.hi[a] + skin) out = 1;
    }
  }
  PetscCall(VecRestoreArray(r_.U, &u));
  int flags[2] = {out, moved}, any[2] = {out, moved};
  if (size_ > 1) PetscCallMPI(MPI_Allreduce(flags, any, 2, MPI_INT, MPI_MAX, comm_));
  *need_migrate = size_ > 1 && any[0];
  *changed = any[1];
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode RhsDriver<D>::totals(Totals *t) {
  PetscFunctionBeginUser;
  const double *u, *m, *rho = nullptr;
  PetscCall(VecGetArrayRead(r_.U, &u));
  PetscCall(r_.parts.get(field::mass, const_cast<double **>(&m)));
  const double Pb = cfg_.ambient_pressure;
  if (Pb > 0) PetscCall(r_.parts.get(field::rho, const_cast<double **>(&rho)));
  double loc[10] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  // Angular momentum about the point mass, or the box centre.
  double centre[3];
  for (int a = 0; a < 3; ++a)
    centre[a] = cfg_.gravity == Gravity::Point ? cfg_.gravity_centre[a] : r_.box.lo[a] + 0.5 * r_.box.length[a];
  for (int i = 0; i < r_.n; ++i) {
    double v2 = 0, r[3] = {0, 0, 0}, vv[3] = {0, 0, 0};
    for (int a = 0; a < D; ++a) {
      const double v = u[D * r_.n + D * i + a];
      v2 += v * v;
      loc[2 + a] += m[i] * v;
      vv[a] = v;
      r[a] = u[D * i + a] - centre[a];
    }
    loc[0] += 0.5 * m[i] * v2;
    loc[1] += m[i] * u[2 * D * r_.n + i];
    if (r_.body) loc[9] += m[i] * potential(u + D * i);
    if (rho && rho[i] > 0) loc[9] += Pb * m[i] / rho[i]; // work against the ambient pressure, P_b V
    loc[5] += m[i];
    loc[6] += m[i] * (r[1] * vv[2] - r[2] * vv[1]);
    loc[7] += m[i] * (r[2] * vv[0] - r[0] * vv[2]);
    loc[8] += m[i] * (r[0] * vv[1] - r[1] * vv[0]);
  }
  PetscCall(r_.parts.restore(field::mass, const_cast<double **>(&m)));
  if (rho) PetscCall(r_.parts.restore(field::rho, const_cast<double **>(&rho)));
  PetscCall(VecRestoreArrayRead(r_.U, &u));
  double glob[10];
  PetscCallMPI(MPI_Allreduce(loc, glob, 10, MPI_DOUBLE, MPI_SUM, comm_));
  t->potential = glob[9];
  for (int a = 0; a < 3; ++a) t->L[a] = glob[6 + a];
  t->kinetic = glob[0];
  t->thermal = glob[1];
  for (int a = 0; a < 3; ++a) t->momentum[a] = glob[2 + a];
  t->mass = glob[5];
  PetscFunctionReturn(PETSC_SUCCESS);
}

template class RhsDriver<1>;
template class RhsDriver<2>;
template class RhsDriver<3>;

} // namespace run_detail
} // namespace sph
