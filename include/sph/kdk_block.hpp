#pragma once
// Individual (hierarchical block) time steps as the PETSc TS type "kdk_block" (DESIGN §7): each
// particle has its own kick-drift-kick step, a power-of-two fraction of a cycle, and only the
// particles whose step ends are evaluated and kicked; every particle drifts (METHODS §4.8).
//
// A cycle starts when every particle is synchronised (the start of the run, an output or the
// end time) and ends at the next one, or after -ts_block_dt_max. Within it a step is cycle / 2^b ticks
// long and starts on a multiple of its own length; a particle closes its step with the derivative at
// its end (the predicted state of every particle: positions drifted, velocities and the other kicked
// entries extrapolated linearly from their step's start), and opens the next one, chosen from its own
// bounds (CFL, energy, force, gravity) and the limiter of Saitoh & Makino (2009, ApJ 697, L99): no
// step longer than 2^L times the steps of its neighbours. A particle whose neighbour's new step is
// that much shorter is woken: its step is cut to end at the next point of the shorter grid, and its
// opening kick is corrected to the shortened length (the drift it already took is kept).
#include <petscts.h>

#include <vector>

#include "sph/common.hpp"

namespace sph {

inline constexpr const char *TSKDKBLOCK = "kdk_block";

/// What the method calls back.
struct KDKBlockHooks {
  /// F at (t, W) for the particles with active[i] != 0 (the other particles' entries are undefined),
  /// and each active particle's own step bound in dt_own. since[i] and before[i]: the lengths of the
  /// particle's current and previous steps (the support-radius prediction).
  PetscErrorCode (*rhs)(void *ctx, PetscReal t, Vec W, Vec F, const char *active, const double *since,
                        const double *before, double *dt_own) = nullptr;
  /// After rhs: per particle, the smallest value[j] over its neighbours j (Hydro::neighbour_min).
  PetscErrorCode (*neighbour_min)(void *ctx, const double *value, double *out) = nullptr;
  void *ctx = nullptr;
};

/// The counters of a run (kept by the run, so that they survive the TS being recreated).
struct KDKBlockStats {
  long long substeps = 0, cycles = 0;
  long long full = 0;          // evaluations of every particle outside a substep (the first one)
  long long updates = 0;       // particle updates: the sum over substeps of the active particles (local)
  long long wakeups = 0;       // steps cut by the limiter (local)
  long long active_last = 0;   // active particles in the last substep (global)
  int bins_last = 0;           // occupied levels after the last substep (global)
  std::vector<long long> steps_per_level; // steps opened on each level b (step = cycle / 2^b; local)
  struct Row {
    double t;
    long long active;
    std::vector<long long> occupancy; // particles on each level after the substep (global)
  };
  std::vector<Row> rows; // one per substep
};

struct KDKBlockSettings {
  int dim = 1;
  PetscInt n = 0;        // local particles
  int limiter = 1;       // L; < 0: off
  int levels = 40;       // the deepest level
  double dt_max = 0;     // > 0: the longest cycle
  KDKBlockHooks hooks;
  KDKBlockStats *stats = nullptr;
};

/// Sets the layout [x (dim n) | v (dim n) | scalar blocks of n], the options and the hooks.
PetscErrorCode TSKDKBlockSetup(TS ts, const KDKBlockSettings &s);
/// The step the method takes next from its current time, its cycle planned to end at target (an
/// output or end time): *dt, and whether the step ends the cycle there (collective).
PetscErrorCode TSKDKBlockNextStep(TS ts, PetscReal target, PetscReal *dt, PetscBool *lands);
/// The state predicted to a time t within the next step (t at least the current time): positions
/// drifted, every particle's velocity and other kicked entries extrapolated along its step, so that a
/// time series row between synchronisation points needs no evaluation.
PetscErrorCode TSKDKBlockPredict(TS ts, PetscReal t, Vec P);
/// Whether every particle is at the end of its step (between cycles).
PetscErrorCode TSKDKBlockSynchronised(TS ts, PetscBool *sync);
/// Each particle's allowed step for the next cycle (carried through reorganisations and restarts,
/// which happen only between cycles). Empty: the first step evaluates every particle.
PetscErrorCode TSKDKBlockGetSteps(TS ts, std::vector<double> *dt);
PetscErrorCode TSKDKBlockSetSteps(TS ts, const double *dt, PetscInt n);
/// The TS type's constructor (registered by register_kdk).
PetscErrorCode TSCreate_KDKBlock(TS ts);

} // namespace sph
