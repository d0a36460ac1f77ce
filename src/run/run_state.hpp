#pragma once
// The state of one run (RunState<D>: the particles, the domain, the state vector, the clock, the
// counters), which the run's parts share, and what they all read (RunContext). The parts, one
// concern each: RunSetup (the initial state), RunRestart (restart and checkpoints), RhsDriver (the
// right-hand side), RunOutput (snapshots, time series), RunSummary (summary.json), RunStops (the ways a
// run stops early), and Simulation (the integrator and the run loop). Internal to the executable; the
// public entry point is sph/simulation.hpp.
#include "sph/simulation.hpp"

#include <petscts.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <climits>
#include <cmath>
#include <cstdarg>
#include <cstring>
#include <fstream>
#include <limits>
#include <memory>
#include <string>

#include "sph/domain.hpp"
#include "sph/fire.hpp"
#include "sph/hydro.hpp"
#include "sph/ii.hpp"
#include "sph/ii_run.hpp"
#include "sph/kdk_block.hpp"
#include "sph/integrator.hpp"
#include "sph/json.hpp"
#include "sph/log.hpp"
#include "sph/options_check.hpp"
#include "sph/particles.hpp"
#include "sph/snapshot.hpp"
#include "sph/stepper.hpp"
#include "sph/sundials.hpp"
#include "sph/version.hpp"
#include "sph/viscosity.hpp"

namespace sph {
namespace run_detail {

// SIGUSR1 / SIGTERM: stop at the end of the step with a checkpoint (the batch system's warning signal;
// mpiexec forwards SIGUSR1 to every rank). The handler (loop.cpp) only sets this flag.
inline volatile std::sig_atomic_t g_stop_signal = 0;
extern "C" void request_stop(int sig);

/// Creates a directory and its parents (rank 0); errors name the path.
inline PetscErrorCode make_dirs(MPI_Comm comm, const std::string &path) {
  PetscFunctionBeginUser;
  int rank, ok = 1;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0) {
    std::string partial;
    for (size_t i = 0; i <= path.size(); ++i) {
      if (i == path.size() || path[i] == '/') {
        if (!partial.empty() && mkdir(partial.c_str(), 0755) != 0 && errno != EEXIST) ok = 0;
      }
      if (i < path.size()) partial += path[i];
    }
    struct stat st;
    if (stat(path.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) ok = 0;
  }
  PetscCallMPI(MPI_Bcast(&ok, 1, MPI_INT, 0, comm));
  PetscCheck(ok, comm, PETSC_ERR_FILE_OPEN, "-output_dir %s: cannot create the directory", path.c_str());
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Peak memory per particle of a whole run, in bytes, by dimension: a lower bound of the slope of
/// the peak resident size against N (all fields, neighbour frames and integrator stages; the measured
/// slopes are in docs/results.md, "Memory per particle"), so that the memory check refuses only runs
/// that cannot fit.
constexpr double kBytesPerParticle[4] = {0.0, 800.0, 1000.0, 2000.0};

/// Bytes of memory this rank may use: its node's available memory (MemAvailable, else the physical
/// memory) shared among the ranks on that node; infinity when neither can be read.
inline double rank_memory_budget(MPI_Comm comm) {
  double avail = 0;
  std::ifstream f("/proc/meminfo");
  std::string key;
  double value;
  std::string unit;
  while (f >> key >> value >> unit)
    if (key == "MemAvailable:") {
      avail = value * 1024.0;
      break;
    }
  if (avail <= 0) {
    const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
    if (pages > 0 && page > 0) avail = static_cast<double>(pages) * static_cast<double>(page);
  }
  if (avail <= 0) return std::numeric_limits<double>::infinity();
  MPI_Comm node;
  int on_node = 1;
  if (MPI_Comm_split_type(comm, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &node) == MPI_SUCCESS) {
    MPI_Comm_size(node, &on_node);
    MPI_Comm_free(&node);
  }
  return avail / on_node;
}

struct Totals {
  double kinetic = 0, thermal = 0, potential = 0, momentum[3] = {0, 0, 0}, mass = 0;
  double L[3] = {0, 0, 0}; // angular momentum about the box centre (the point mass if there is one)
  double energy() const { return kinetic + thermal + potential; }
};


template <int D> class RunSetup;
template <int D> class RunRestart;
template <int D> class RhsDriver;
template <int D> class RunOutput;
template <int D> class RunSummary;
template <int D> class RunStops;
template <int D> class Simulation;

/// Snapshots: the initial state and a failure as they are; regular, final and checkpoint snapshots
/// after an evaluation at the current state (consistent derived fields) whose effects are undone
/// afterwards (except at the end), so output never changes the run. Every snapshot carries the run's
/// own state for -restart.
enum class Output { Initial, Regular, Final, Failure, Checkpoint };

/// The run's scalars a restart takes back as they were written (/RestartState attributes), with the
/// value a snapshot without the key gives; the one list the writer and the reader both use.
struct RestartScalar {
  std::string key;
  double *value;
  double fallback;
};

template <int D> struct RunState {
  RunState(MPI_Comm comm_in, const Config &cfg_in, const Scene &scene_in)
      : comm(comm_in), cfg(cfg_in), scene(scene_in), box(scene_in.box(cfg_in)), hydro(cfg_in, box, dom) {}
  ~RunState() {
    stepper.reset();
    if (U) VecDestroy(&U);
    if (F) VecDestroy(&F);
  }
  /// Calls fn(view) with a view of the owned particles (swarm fields, state unpacked first).
  template <class Fn> PetscErrorCode with_view(Fn &&fn);
  int block(int k) const { return (2 * D + 1 + k) * n; } // offset of state block k
  int state_size() const { return (2 * D + 1 + static_cast<int>(state_fields.size())) * n; }
  TS ts() const { return stepper ? stepper->ts() : nullptr; }

  MPI_Comm comm;
  const Config &cfg;
  const Scene &scene;
  // The run's parts, set by Simulation's constructor.
  RunSetup<D> *setup = nullptr;
  RunRestart<D> *restart = nullptr;
  RhsDriver<D> *rhs = nullptr;
  RunOutput<D> *out = nullptr;
  RunSummary<D> *summary = nullptr;
  RunStops<D> *stops = nullptr;
  Simulation<D> *sim = nullptr;

  Box box;
  Domain dom;
  Particles parts;
  Hydro<D> hydro;
  std::unique_ptr<Stepper> stepper; // the integrator, behind the run loop's one interface
  TsStepper *tss = nullptr;         // the stepper, when it is a PETSc TS (-integrator ts)
  SundialsStepper *sun = nullptr;   // ... when it is SUNDIALS (-integrator arkode|cvode)
  std::unique_ptr<IIRun<D>> ii;     // -velocity_separation ii
  std::unique_ptr<Fire> fire;       // -relax_fire
  bool relaxed = false;             // -relax_fire_tolerance reached: the run ends
  double fire_a_rms = 0;            // the rms acceleration after the last FIRE step
  // The disorder measure: computed by the evaluations of a step that lands on a time series row (and
  // the set-up's), so that a row reads it from its own state at no cost to the other steps.
  bool want_disorder = true;
  double disorder_e0 = 0;
  bool kdk = false, ii_in_rhs = false;
  KDKBlockStats block_stats; // -ts_type kdk_block: its counters and per-substep record
  double block_frame_error = 0; // -test_block_frame: the largest relative difference seen
  double block_mid_cycle = 0;   // 1 when a snapshot is written between synchronisation points
  bool ii_failure_warned = false; // -ii_on_divergence continue: said once
  Vec U = nullptr, F = nullptr;
  std::vector<std::string> state_fields; // scalar state blocks after u in the Vec (alpha, alpha_diff)
  double dt_body = std::numeric_limits<double>::infinity(); // force bound including gravity
  // Scales of the adaptive integrators' absolute tolerances (-ts_atol, -arkode_atol, -cvode_atol):
  // positions by the mean support radius L, velocities by V = sqrt(<v^2> + gamma (gamma - 1) <u>)
  // (mass-weighted), internal energies by V^2, so that the tolerances do not depend on the units.
  // Fixed at t = 0 and carried by restarts.
  double tol_scale[3] = {0, 0, 0};
  bool body = false;
  int n = 0;
  PetscInt n_total = 0;
  long long n_fixed = 0;
  // The clock.
  double t = 0, dt = 0, t_end = 0, t_last_eval = 0, t_prev_eval = 0;
  long long step = 0, rhs_evals = 0;
  double next_output = 0, next_diag = 0, dt_adapt = 0;
  bool restarted = false, restart_kdk_valid = false;
  long long step0 = 0; // step the run (or the restarted segment) began at
  double t_start = 0;
  long long rhs0 = 0;
  std::string dt_reason = "cfl";
  // Counters and timings.
  long long redo_total = 0, density_total = 0; // particles that failed the H guess / all, over the evaluations
  double wall_start = 0, wall_setup = 0, last_progress = 0;
  double time_output = 0, time_rhs = 0, time_rebuild = 0, time_migrate = 0, bytes_output = 0;
  int migrations = 0, rebalances = 0;
  double cell_hint = 0, imbalance = 1.0, imbalance_max = 1.0;
  double step_wall_max = 0, output_wall_max = 0;
  // Outputs.
  int snapshot_index = 0;
  double last_checkpoint = 0;
  std::vector<std::string> checkpoints; // written this run, oldest first (the last two are kept)
  bool series_header = false;
  // Conservation and the scene's record.
  double L0[3] = {0, 0, 0};
  Totals initial;
  double max_energy_drift = 0;
  // -eos_ambient_pressure: the largest fraction of particles with P < P_b seen (P - P_b < 0 there:
  // SPH's tensile instability) and the first diagnostics time any had it (-1: never)
  double ambient_tension_max = 0, ambient_tension_time = -1;
  Json errors = Json::object();
  // How the run stopped.
  Json stopped;
  bool stopped_early = false;
  double bound_max = 0; ///< the largest explicit step bound so far (check_dt_min)
};

/// What every part of the run reads: the communicator and its rank and size, the options and the
/// scene. A base that does not depend on D, so that a part's methods name these directly.
class RunContext {
public:
  RunContext(MPI_Comm comm, const Config &cfg, const Scene &scene) : comm_(comm), cfg_(cfg), scene_(scene) {
    MPI_Comm_rank(comm_, &rank_);
    MPI_Comm_size(comm_, &size_);
  }

protected:
  MPI_Comm comm_;
  const Config &cfg_;
  const Scene &scene_;
  int rank_ = 0, size_ = 1;
};

template <int D> template <class Fn> PetscErrorCode RunState<D>::with_view(Fn &&fn) {
  PetscFunctionBeginUser;
  PetscCall(setup->unpack());
  double *px, *pv, *m, *u, *rho, *P, *H, *fx, *al = nullptr;
  std::int64_t *id;
  PetscCall(parts.get(field::coordinates, &px));
  PetscCall(parts.get(field::velocity, &pv));
  PetscCall(parts.get(field::mass, &m));
  PetscCall(parts.get(field::u, &u));
  PetscCall(parts.get(field::rho, &rho));
  PetscCall(parts.get(field::pressure, &P));
  PetscCall(parts.get(field::H, &H));
  PetscCall(parts.get(field::fixed, &fx));
  PetscCall(parts.get_ids(&id));
  if (parts.has(field::alpha)) PetscCall(parts.get(field::alpha, &al));
  ParticleView view;
  view.dim = D, view.n = n, view.x = px, view.v = pv, view.m = m, view.u = u, view.rho = rho, view.P = P;
  view.H = H, view.fixed = fx, view.id = id, view.alpha = al;
  double *fluid = nullptr; // mass-matrix form: the state holds V, the diagnostics want u = S V
  if (cfg.ii && cfg.ii_mass_matrix) {
    PetscCall(parts.get(field::ii_velocity, &fluid));
    view.v = fluid;
  }
  PetscErrorCode ierr = fn(view);
  if (fluid) PetscCall(parts.restore(field::ii_velocity, &fluid));
  if (al) PetscCall(parts.restore(field::alpha, &al));
  PetscCall(parts.restore_ids(&id));
  PetscCall(parts.restore(field::fixed, &fx));
  PetscCall(parts.restore(field::H, &H));
  PetscCall(parts.restore(field::pressure, &P));
  PetscCall(parts.restore(field::rho, &rho));
  PetscCall(parts.restore(field::u, &u));
  PetscCall(parts.restore(field::mass, &m));
  PetscCall(parts.restore(field::velocity, &pv));
  PetscCall(parts.restore(field::coordinates, &px));
  PetscCall(ierr);
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace run_detail
} // namespace sph
