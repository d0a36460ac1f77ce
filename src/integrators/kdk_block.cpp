// The kdk_block TS type: individual power-of-two kick-drift-kick steps (sph/kdk_block.hpp).
#include "sph/kdk_block.hpp"

#include <petsc/private/tsimpl.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "integrators/kdk_data.hpp"

namespace sph {

namespace {

using Tick = long long;

struct KDKBlock : kdk_detail::KDK {
  KDKBlockSettings set;
  Vec Fs = nullptr;             // scratch: the derivative of an evaluation (active entries copied to F)
  bool in_cycle = false;        // false: every particle is synchronised
  double t_cycle = 0, tick = 0; // the cycle's start and its tick, cycle / 2^levels
  Tick T = 0, T_next = 0;       // now and the end of the next substep, in ticks from the cycle's start
  std::vector<Tick> T0, T1;     // each particle's step [T0, T1)
  std::vector<char> opening;    // the step opened at T0 still needs its first half kick
  std::vector<double> dt_lim;   // each particle's allowed step (own bounds and limiter)
  std::vector<double> before;   // the length of each particle's previous step
  std::vector<char> active;
  std::vector<PetscInt> active_list, open_list, woken_list; // the particles active, opening, woken
  std::vector<double> since, dt_own, value, nmin, coef;
  long long too_short = 0;      // particles whose allowed step is shorter than a tick (local)
  std::vector<long long> occupancy; // particles whose current step is on each level (local)
  Tick cycle_ticks() const { return Tick(1) << set.levels; }
  double cycle_end() const { return t_cycle + std::ldexp(tick, set.levels); }
  /// Particle i's current step, in time.
  double length(PetscInt i) const { return static_cast<double>(T1[i] - T0[i]) * tick; }
};

KDKBlock *data(TS ts) { return static_cast<KDKBlock *>(static_cast<kdk_detail::KDK *>(ts->data)); }

/// Applies fn(entry, particle) to every entry after the position block: the velocities (dim per
/// particle) and the scalar blocks (n each).
template <class Fn> void each_kicked(const KDKBlock &b, PetscInt N, Fn &&fn) {
  const PetscInt n = b.set.n, d = b.set.dim, nx = d * n;
  for (PetscInt i = 0; i < n; ++i)
    for (PetscInt a = 0; a < d; ++a) fn(nx + d * i + a, i);
  for (PetscInt e0 = 2 * nx; e0 + n <= N; e0 += n)
    for (PetscInt i = 0; i < n; ++i) fn(e0 + i, i);
}

/// Applies fn(entry, particle) to the kicked entries of the particles in list.
template <class Fn> void each_kicked_of(const KDKBlock &b, PetscInt N, const std::vector<PetscInt> &list, Fn &&fn) {
  const PetscInt n = b.set.n, d = b.set.dim, nx = d * n;
  for (PetscInt i : list)
    for (PetscInt a = 0; a < d; ++a) fn(nx + d * i + a, i);
  for (PetscInt e0 = 2 * nx; e0 + n <= N; e0 += n)
    for (PetscInt i : list) fn(e0 + i, i);
}

/// u += coef[particle] * f over the kicked entries of the particles in list.
PetscErrorCode kick(KDKBlock &b, Vec U, Vec F, const std::vector<PetscInt> &list) {
  PetscFunctionBeginUser;
  PetscInt N;
  PetscScalar *u;
  const PetscScalar *f;
  PetscCall(VecGetLocalSize(U, &N));
  PetscCall(VecGetArray(U, &u));
  PetscCall(VecGetArrayRead(F, &f));
  each_kicked_of(b, N, list, [&](PetscInt e, PetscInt i) { u[e] += b.coef[i] * f[e]; });
  PetscCall(VecRestoreArrayRead(F, &f));
  PetscCall(VecRestoreArray(U, &u));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// The longest step in ticks a particle may open at tick T: a power of two no longer than its allowed
/// step and dividing T (so that it lies on its level's grid), or 0 if even one tick is too long.
Tick step_ticks(const KDKBlock &b, double dt_allowed, Tick T) {
  Tick s = b.cycle_ticks();
  while (s > 0 && (static_cast<double>(s) * b.tick > dt_allowed || T % s != 0)) s >>= 1;
  return s;
}

/// The level of a step of s ticks (rounded down to a power of two): levels - log2(s).
int level_of(const KDKBlock &b, Tick s) { return b.set.levels - (63 - __builtin_clzll(static_cast<unsigned long long>(s))); }

/// After an evaluation: each active particle's allowed step from its own bound and the limiter, and
/// the inactive particles woken by a neighbour's shorter step (collective).
PetscErrorCode limit_steps(KDKBlock &b, Vec U, Tick now) {
  PetscFunctionBeginUser;
  const PetscInt n = b.set.n;
  const int L = b.set.limiter;
  for (PetscInt i = 0; i < n; ++i) // neighbours see an active particle's own bound, an inactive one's step
    b.value[i] = b.active[i] ? b.dt_own[i] : b.length(i);
  if (L >= 0) PetscCall(b.set.hooks.neighbour_min(b.set.hooks.ctx, b.value.data(), b.nmin.data()));
  const double factor = std::ldexp(1.0, L >= 0 ? L : 0);
  for (PetscInt i = 0; i < n; ++i) {
    const double bound = L >= 0 ? factor * b.nmin[i] : std::numeric_limits<double>::infinity();
    if (b.active[i]) {
      b.dt_lim[i] = std::min(b.dt_own[i], bound);
      continue;
    }
    if (L < 0 || !(b.length(i) > bound)) continue;
    // Woken: cut the step to end at the next point after now of the grid the limiter allows.
    Tick s = b.cycle_ticks();
    while (s > 1 && static_cast<double>(s) * b.tick > bound) s >>= 1;
    const Tick end = (now / s + 1) * s;
    if (end >= b.T1[i]) continue;
    b.coef[i] = 0.5 * static_cast<double>(end - b.T1[i]) * b.tick; // the opening kick, shortened
    b.woken_list.push_back(i);
    --b.occupancy[level_of(b, b.T1[i] - b.T0[i])], ++b.occupancy[level_of(b, end - b.T0[i])];
    b.T1[i] = end;
    ++b.set.stats->wakeups;
  }
  PetscCall(kick(b, U, b.F, b.woken_list));
  b.woken_list.clear();
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// The first evaluation (no cached derivative or allowed steps): every particle, at the current state
/// (their steps, since and before still zero from TSKDKBlockSetup).
PetscErrorCode evaluate_all(TS ts, KDKBlock &b) {
  PetscFunctionBeginUser;
  const PetscInt n = b.set.n;
  b.active.assign(n, 1), b.dt_lim.resize(n);
  PetscCall(b.set.hooks.rhs(b.set.hooks.ctx, ts->ptime, ts->vec_sol, b.F, b.active.data(), b.since.data(),
                            b.before.data(), b.dt_own.data()));
  b.valid = PETSC_TRUE;
  b.T = 0;
  PetscCall(limit_steps(b, ts->vec_sol, 0));
  b.set.stats->updates += n;
  ++b.set.stats->full;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// A new cycle from the synchronised state: its length, tick and every particle's first step.
PetscErrorCode plan_cycle(TS ts, KDKBlock &b, PetscReal target) {
  PetscFunctionBeginUser;
  double len = target - ts->ptime;
  if (b.set.dt_max > 0) len = std::min(len, b.set.dt_max);
  PetscCheck(len > 0, PetscObjectComm((PetscObject)ts), PETSC_ERR_ARG_WRONGSTATE,
             "kdk_block: a cycle from t = %g to %g is empty", static_cast<double>(ts->ptime),
             static_cast<double>(target));
  b.t_cycle = ts->ptime, b.tick = std::ldexp(len, -b.set.levels), b.T = 0;
  const PetscInt n = b.set.n;
  b.opening.assign(n, 1), b.coef.resize(n);
  b.before.assign(n, 0.0); // (the first step of a cycle predicts H without the previous one: as after a restart)
  b.open_list.resize(n);
  b.occupancy.assign(static_cast<size_t>(b.set.levels) + 1, 0);
  for (PetscInt i = 0; i < n; ++i) {
    Tick s = step_ticks(b, b.dt_lim[i], 0);
    if (s == 0) s = 1, ++b.too_short; // (refused by TSKDKBlockNextStep)
    b.T0[i] = 0, b.T1[i] = s, b.open_list[i] = i;
    ++b.set.stats->steps_per_level[level_of(b, s)];
    ++b.occupancy[level_of(b, s)];
  }
  b.in_cycle = true;
  ++b.set.stats->cycles;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode TSSetUp_KDKBlock(TS ts) {
  PetscFunctionBeginUser;
  KDKBlock &b = *data(ts);
  if (!b.F) PetscCall(VecDuplicate(ts->vec_sol, &b.F));
  if (!b.W) PetscCall(VecDuplicate(ts->vec_sol, &b.W));
  if (!b.Fs) PetscCall(VecDuplicate(ts->vec_sol, &b.Fs));
  PetscCheck(b.set.hooks.rhs && b.set.stats, PetscObjectComm((PetscObject)ts), PETSC_ERR_ARG_WRONGSTATE,
             "kdk_block: call TSKDKBlockSetup()");
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode TSReset_KDKBlock(TS ts) {
  PetscFunctionBeginUser;
  KDKBlock &b = *data(ts);
  PetscCall(VecDestroy(&b.F));
  PetscCall(VecDestroy(&b.W));
  PetscCall(VecDestroy(&b.Fs));
  b.valid = PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode TSDestroy_KDKBlock(TS ts) {
  PetscFunctionBeginUser;
  PetscCall(TSReset_KDKBlock(ts));
  delete data(ts);
  ts->data = nullptr;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// The predicted state W at the end of the substep: positions as drifted, each particle's kicked
/// entries extrapolated from its step's start, u0 + a0 (t - t0) = u_half + a0 (t - t_mid).
PetscErrorCode predict(KDKBlock &b, Vec U) {
  PetscFunctionBeginUser;
  PetscInt N;
  const PetscScalar *u, *f;
  PetscScalar *w;
  PetscCall(VecGetLocalSize(U, &N));
  PetscCall(VecGetArrayRead(U, &u));
  PetscCall(VecGetArrayRead(b.F, &f));
  PetscCall(VecGetArray(b.W, &w));
  const PetscInt nx = b.set.dim * b.set.n;
  for (PetscInt e = 0; e < nx; ++e) w[e] = u[e];
  for (PetscInt i = 0; i < b.set.n; ++i) // (an active particle: half its step, T1 being T_next)
    b.coef[i] = (static_cast<double>(b.T_next) - 0.5 * static_cast<double>(b.T0[i] + b.T1[i])) * b.tick;
  each_kicked(b, N, [&](PetscInt e, PetscInt i) { w[e] = u[e] + b.coef[i] * f[e]; });
  PetscCall(VecRestoreArray(b.W, &w));
  PetscCall(VecRestoreArrayRead(b.F, &f));
  PetscCall(VecRestoreArrayRead(U, &u));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// The active particles' entries of the evaluation Fs into the cached derivative F.
PetscErrorCode take_active(KDKBlock &b) {
  PetscFunctionBeginUser;
  PetscInt N;
  const PetscScalar *fs;
  PetscScalar *f;
  PetscCall(VecGetLocalSize(b.F, &N));
  PetscCall(VecGetArrayRead(b.Fs, &fs));
  PetscCall(VecGetArray(b.F, &f));
  const PetscInt d = b.set.dim;
  for (PetscInt i : b.active_list)
    for (PetscInt a = 0; a < d; ++a) f[d * i + a] = fs[d * i + a];
  each_kicked_of(b, N, b.active_list, [&](PetscInt e, PetscInt) { f[e] = fs[e]; });
  PetscCall(VecRestoreArray(b.F, &f));
  PetscCall(VecRestoreArrayRead(b.Fs, &fs));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Each active particle opens its next step at T_next (none at the end of the cycle).
void open_steps(KDKBlock &b) {
  const bool end = b.T_next == b.cycle_ticks();
  for (PetscInt i : b.active_list) {
    const Tick closed = b.T1[i] - b.T0[i];
    b.before[i] = b.length(i);
    b.T0[i] = b.T_next;
    if (end) {
      b.T1[i] = b.T_next;
      continue;
    }
    Tick s = step_ticks(b, b.dt_lim[i], b.T_next);
    if (s == 0) s = 1, ++b.too_short; // (refused by TSKDKBlockNextStep)
    --b.occupancy[level_of(b, closed)], ++b.occupancy[level_of(b, s)];
    b.T1[i] = b.T_next + s, b.opening[i] = 1;
    b.open_list.push_back(i);
    ++b.set.stats->steps_per_level[level_of(b, s)];
  }
}

/// The substep's row of the record: its active particles and the particles on each level (collective).
PetscErrorCode record(TS ts, KDKBlock &b, double t, long long n_active) {
  PetscFunctionBeginUser;
  KDKBlockStats &st = *b.set.stats;
  KDKBlockStats::Row row{t, n_active, b.occupancy}; // (at the end of a cycle: the steps just closed)
  const MPI_Comm comm = PetscObjectComm((PetscObject)ts);
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, row.occupancy.data(), static_cast<int>(row.occupancy.size()), MPI_LONG_LONG,
                             MPI_SUM, comm));
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &row.active, 1, MPI_LONG_LONG, MPI_SUM, comm));
  st.active_last = row.active;
  st.bins_last = static_cast<int>(std::count_if(row.occupancy.begin(), row.occupancy.end(), [](long long c) { return c > 0; }));
  st.rows.push_back(std::move(row));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// One substep: the opening kicks due, the drift of everyone, the evaluation and closing kick of the
/// particles whose step ends, their next steps, the limiter's wake-ups.
PetscErrorCode TSStep_KDKBlock(TS ts) {
  PetscFunctionBeginUser;
  KDKBlock &b = *data(ts);
  Vec U = ts->vec_sol;
  PetscCheck(b.in_cycle && b.T_next > b.T, PetscObjectComm((PetscObject)ts), PETSC_ERR_ARG_WRONGSTATE,
             "kdk_block: TSKDKBlockNextStep() plans each step");
  PetscCall(TSPreStage(ts, ts->ptime));
  const PetscInt n = b.set.n, nx = b.set.dim * n;
  for (PetscInt i : b.open_list) b.coef[i] = 0.5 * b.length(i), b.opening[i] = 0;
  PetscCall(kick(b, U, b.F, b.open_list));
  b.open_list.clear();
  const double dt = static_cast<double>(b.T_next - b.T) * b.tick;
  {
    PetscScalar *u;
    PetscCall(VecGetArray(U, &u));
    for (PetscInt e = 0; e < nx; ++e) u[e] += dt * u[nx + e];
    PetscCall(VecRestoreArray(U, &u));
  }
  b.active_list.clear();
  for (PetscInt i = 0; i < n; ++i) {
    b.active[i] = b.T1[i] == b.T_next;
    b.since[i] = static_cast<double>(b.T_next - b.T0[i]) * b.tick;
    if (b.active[i]) b.active_list.push_back(i);
  }
  const long long n_active = static_cast<long long>(b.active_list.size());
  PetscCall(predict(b, U));
  const bool end = b.T_next == b.cycle_ticks();
  const double t_new = end ? b.cycle_end() : b.t_cycle + static_cast<double>(b.T_next) * b.tick;
  PetscCall(b.set.hooks.rhs(b.set.hooks.ctx, t_new, b.W, b.Fs, b.active.data(), b.since.data(), b.before.data(),
                            b.dt_own.data()));
  PetscCall(take_active(b));
  for (PetscInt i : b.active_list) b.coef[i] = 0.5 * b.length(i);
  PetscCall(kick(b, U, b.F, b.active_list));
  PetscCall(limit_steps(b, U, b.T_next));
  open_steps(b);
  b.T = b.T_next;
  b.set.stats->updates += n_active;
  ++b.set.stats->substeps;
  PetscCall(record(ts, b, t_new, n_active));
  if (end) b.in_cycle = false;
  PetscCall(TSPostStage(ts, t_new, 0, &U));
  ts->ptime = t_new;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode TSView_KDKBlock(TS ts, PetscViewer viewer) {
  PetscFunctionBeginUser;
  KDKBlock &b = *data(ts);
  PetscBool ascii;
  PetscCall(PetscObjectTypeCompare((PetscObject)viewer, PETSCVIEWERASCII, &ascii));
  if (ascii)
    PetscCall(PetscViewerASCIIPrintf(viewer,
                                     "  kick-drift-kick with individual power-of-two steps (sph): limiter %d, "
                                     "%d levels, %lld substeps, %lld particle updates\n",
                                     b.set.limiter, b.set.levels, b.set.stats ? b.set.stats->substeps : 0LL,
                                     b.set.stats ? b.set.stats->updates : 0LL));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode get_block(TS ts, KDKBlock **b) {
  PetscFunctionBeginUser;
  PetscBool is;
  PetscCall(PetscObjectTypeCompare((PetscObject)ts, TSKDKBLOCK, &is));
  PetscCheck(is, PetscObjectComm((PetscObject)ts), PETSC_ERR_ARG_WRONG, "not a kdk_block TS");
  *b = data(ts);
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace

PetscErrorCode TSCreate_KDKBlock(TS ts) {
  PetscFunctionBeginUser;
  kdk_detail::install(ts, {TSSetUp_KDKBlock, TSStep_KDKBlock, TSReset_KDKBlock, TSDestroy_KDKBlock, TSView_KDKBlock},
                      new KDKBlock());
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode TSKDKBlockSetup(TS ts, const KDKBlockSettings &s) {
  PetscFunctionBeginUser;
  KDKBlock *b = nullptr;
  PetscCall(get_block(ts, &b));
  b->set = s;
  b->n_position = s.dim * s.n;
  const PetscInt n = s.n;
  b->T0.assign(n, 0), b->T1.assign(n, 0), b->opening.assign(n, 0), b->before.assign(n, 0.0);
  b->active.assign(n, 0), b->since.assign(n, 0.0), b->dt_own.assign(n, 0.0), b->value.assign(n, 0.0);
  b->nmin.assign(n, 0.0), b->coef.assign(n, 0.0);
  b->active_list.clear(), b->open_list.clear(), b->woken_list.clear();
  if (s.stats->steps_per_level.size() < static_cast<size_t>(s.levels) + 1)
    s.stats->steps_per_level.resize(static_cast<size_t>(s.levels) + 1, 0);
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode TSKDKBlockNextStep(TS ts, PetscReal target, PetscReal *dt, PetscBool *lands) {
  PetscFunctionBeginUser;
  KDKBlock *b = nullptr;
  PetscCall(get_block(ts, &b));
  PetscCall(TSSetUp(ts));
  if (!b->valid || b->dt_lim.size() != static_cast<size_t>(b->set.n)) PetscCall(evaluate_all(ts, *b));
  if (!b->in_cycle) PetscCall(plan_cycle(ts, *b, target));
  Tick next[2] = {b->cycle_ticks(), -b->too_short};
  for (PetscInt i = 0; i < b->set.n; ++i)
    if (b->T1[i] > b->T) next[0] = std::min(next[0], b->T1[i]);
  const MPI_Comm comm = PetscObjectComm((PetscObject)ts);
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, next, 2, MPI_LONG_LONG, MPI_MIN, comm));
  double shortest = std::numeric_limits<double>::infinity();
  if (next[1] != 0) { // (the message's number)
    for (PetscInt i = 0; i < b->set.n; ++i) shortest = std::min(shortest, b->dt_lim[i]);
    PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &shortest, 1, MPI_DOUBLE, MPI_MIN, comm));
  }
  PetscCheck(next[1] == 0, comm, PETSC_ERR_USER,
             "kdk_block: a particle needs a step of %g, shorter than the cycle's %g / 2^%d: raise -ts_block_levels "
             "or shorten the cycle with -ts_block_dt_max",
             shortest, b->cycle_end() - b->t_cycle, b->set.levels);
  b->T_next = next[0];
  *lands = next[0] == b->cycle_ticks() ? PETSC_TRUE : PETSC_FALSE;
  *dt = *lands ? b->cycle_end() - ts->ptime
               : static_cast<double>(next[0] - b->T) * b->tick;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode TSKDKBlockPredict(TS ts, PetscReal t, Vec P) {
  PetscFunctionBeginUser;
  KDKBlock *b = nullptr;
  PetscCall(get_block(ts, &b));
  PetscInt N;
  const PetscScalar *u, *f;
  PetscScalar *p;
  PetscCall(VecGetLocalSize(ts->vec_sol, &N));
  PetscCall(VecGetArrayRead(ts->vec_sol, &u));
  PetscCall(VecGetArrayRead(b->F, &f));
  PetscCall(VecGetArray(P, &p));
  const double now = ts->ptime, tau = t - now;
  const PetscInt n = b->set.n, d = b->set.dim, nx = d * n;
  // A particle whose step opens now holds its velocity at now (the opening half kick is due); the
  // others hold the velocity of their step's middle and drift with it.
  auto half = [&](PetscInt i) { return b->in_cycle && b->opening[i] ? 0.5 * b->length(i) : 0.0; };
  for (PetscInt i = 0; i < n; ++i)
    for (PetscInt a = 0; a < d; ++a) p[d * i + a] = u[d * i + a] + tau * (u[nx + d * i + a] + half(i) * f[nx + d * i + a]);
  each_kicked(*b, N, [&](PetscInt e, PetscInt i) {
    const bool opens = !b->in_cycle || b->opening[i];
    const double since_mid = opens ? tau : t - (b->t_cycle + 0.5 * static_cast<double>(b->T0[i] + b->T1[i]) * b->tick);
    p[e] = u[e] + since_mid * f[e];
  });
  PetscCall(VecRestoreArray(P, &p));
  PetscCall(VecRestoreArrayRead(b->F, &f));
  PetscCall(VecRestoreArrayRead(ts->vec_sol, &u));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode TSKDKBlockSynchronised(TS ts, PetscBool *sync) {
  PetscFunctionBeginUser;
  KDKBlock *b = nullptr;
  PetscCall(get_block(ts, &b));
  *sync = b->in_cycle ? PETSC_FALSE : PETSC_TRUE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode TSKDKBlockGetSteps(TS ts, std::vector<double> *dt) {
  PetscFunctionBeginUser;
  KDKBlock *b = nullptr;
  PetscCall(get_block(ts, &b));
  *dt = b->dt_lim;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode TSKDKBlockSetSteps(TS ts, const double *dt, PetscInt n) {
  PetscFunctionBeginUser;
  KDKBlock *b = nullptr;
  PetscCall(get_block(ts, &b));
  b->dt_lim.assign(dt, dt + n);
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace sph
