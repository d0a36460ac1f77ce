#pragma once
// Simulation<D>: one run of a scene -- set-up, the right-hand side, the run loop, output -- split by
// concern over src/run/*.cpp and src/io/{output,summary}.cpp (each instantiates the members it defines
// for D = 1, 2, 3). Internal to the executable; the public entry point is sph/simulation.hpp.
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
#include "sph/hydro.hpp"
#include "sph/ii.hpp"
#include "sph/ii_run.hpp"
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

template <int D> class Simulation {
public:
  Simulation(MPI_Comm comm, const Config &cfg, const Scene &scene)
      : comm_(comm), cfg_(cfg), scene_(scene), box_(scene.box(cfg)), hydro_(cfg_, box_, dom_) {
    MPI_Comm_rank(comm_, &rank_);
    MPI_Comm_size(comm_, &size_);
  }
  ~Simulation() {
    stepper_.reset();
    if (U_) VecDestroy(&U_);
    if (F_) VecDestroy(&F_);
  }
  PetscErrorCode setup();
  PetscErrorCode count_scene(double *hmax, long long *count);
  void own_particles(std::vector<ParticleInit> *mine);
  PetscErrorCode warn_h_capped();
  PetscErrorCode initial_velocities();
  PetscErrorCode run();
  PetscErrorCode bench();

private:
  static PetscErrorCode rhs_callback(TS, PetscReal t, Vec U, Vec F, void *ctx) {
    return static_cast<Simulation *>(ctx)->evaluate(U, F, t);
  }
  static PetscErrorCode drift_callback(void *ctx, Vec U, PetscReal dt, PetscScalar *vd) {
    auto *s = static_cast<Simulation *>(ctx);
    return s->ii_->drift({s->step_, s->t_}, s->n_, U, vd, dt);
  }
  static PetscErrorCode sundials_callback(void *ctx, double t, Vec U, Vec F, int part) {
    return static_cast<Simulation *>(ctx)->evaluate(U, F, t, part);
  }
  /// part: 0 everything, 1 all but the external gravity, 2 the external gravity only (IMEX split).
  PetscErrorCode evaluate(Vec U, Vec F, double t, int part = 0);
  PetscErrorCode implicit_gravity(Vec U, Vec F);
  PetscErrorCode predict_support_radii(double t, double *H, const double *div);
  PetscErrorCode hold_fixed(double *f, const HydroOutput &out);
  /// External gravity: adds its accelerations for positions x (owned particles), returns the
  /// force time-step bound of the total accelerations.
  void body_force(const double *x, double *acc, const double *H, double *dt_bound) const;
  double potential(const double *x) const;
  PetscErrorCode create_integrator();
  /// After the set-up and after every step: a solve that did not converge since the last check stops
  /// the run with a diagnostic snapshot, or with -ii_on_divergence continue is reported once.
  PetscErrorCode check_ii_failure();
  /// Stops with a diagnostic snapshot when the step falls below -ts_dt_min or, without it, when an
  /// explicit bound cannot advance the run.
  PetscErrorCode check_dt_min(double dt, const char *constraint);
  /// Without -ts_dt_min: stops with a diagnostic snapshot when an adaptive step falls below
  /// kCollapse times the explicit bound.
  PetscErrorCode check_collapse(double dt, double bound);
  static constexpr double kCollapse = 1e-10;
  /// -wall_time_limit and the stop signals: true when the run must stop now (collective).
  PetscErrorCode stop_requested(double step_wall, std::string *why);
  /// Writes a checkpoint, the time series and the summary, and says how to continue.
  PetscErrorCode stop_early(const std::string &why);
  double step_wall_max_ = 0, output_wall_max_ = 0;
  Json stopped_;
  bool stopped_early_ = false;
  PetscErrorCode first_bad_particle(const double *u, bool with_u, long long *gid, double *u_bad);
  std::string remedy() const;
  PetscErrorCode stop_nonfinite(long long id, double t);
  double bound_max_ = 0; ///< the largest explicit step bound so far (check_dt_min)
  /// In-run failure: writes failure.h5 (the derived fields of the last evaluation) and stops with
  /// "<message>; diagnostic snapshot DIR/failure.h5" (printf-style message).
  PetscErrorCode stop_with_snapshot(const char *format, ...) __attribute__((format(printf, 2, 3)));
  PetscErrorCode create_state();
  PetscErrorCode pack();
  PetscErrorCode unpack();
  PetscErrorCode create_ts();
  PetscErrorCode rebuild(bool migrate, bool rebalance = false);
  PetscErrorCode balanced_domain();
  PetscErrorCode post_step(bool wrap_periodic, bool *need_migrate, bool *changed);
  PetscErrorCode totals(Totals *t);
  /// Snapshots: the initial state and a failure as they are; regular, final and checkpoint
  /// snapshots after an evaluation at the current state (consistent derived fields) whose effects
  /// are undone afterwards (except at the end), so output never changes the run. Every snapshot
  /// carries the run's own state for -restart.
  enum class Output { Initial, Regular, Final, Failure, Checkpoint };
  PetscErrorCode write_output(Output kind);
  PetscErrorCode copy_fields(std::vector<std::vector<double>> *saved, bool back);
  PetscErrorCode kdk_cache(std::vector<double> *kdk_rhs);
  struct EvalTimes { // the loop's evaluation times and body-force bound, saved around an output
    double dt_body, t_last, t_prev;
  };
  PetscErrorCode snapshot_header(bool regular, const HydroStats &ms, double r_cut, EvalTimes ev,
                                 long long rhs_evals, bool kdk_valid, SnapshotHeader *h);
  void restart_fields(const std::vector<std::vector<double>> &saved, const std::vector<double> &kdk_rhs,
                      std::vector<SnapshotField> *fields);
  void rotate_checkpoints(const std::string &path);
  PetscErrorCode register_fields();
  PetscErrorCode init_module_state();
  PetscErrorCode restart_setup();
  PetscErrorCode read_restart_particles(const SnapshotReader &r, long long start, long long count);
  PetscErrorCode read_restart_scalars(const SnapshotReader &r, double r_cut);
  /// The run's scalars a restart takes back as they were written (/RestartState attributes), with the
  /// value a snapshot without the key gives; the one list the writer and the reader both use.
  struct RestartScalar {
    std::string key;
    double *value;
    double fallback;
  };
  std::vector<RestartScalar> restart_scalars();
  PetscErrorCode restart_timeseries();
  /// kdk's cached end-of-step derivative: into the swarm (accel, du_dt, alpha_dt) before the
  /// particles are reorganised, and from there into the (new) TS.
  PetscErrorCode stash_kdk_cache(bool *valid);
  PetscErrorCode install_kdk_cache();
  PetscErrorCode checkpoint();
  PetscErrorCode write_summary();
  void summary_method(Json &m, const HydroStats &s) const;
  PetscErrorCode summary_integrator(Json &it, Json &m, double wall) const;
  void summary_conservation(Json &c, const Totals &fin) const;
  PetscErrorCode write_json_file(const std::string &path, const Json &j) const;
  PetscErrorCode print_phase_times(double wall) const;
  PetscErrorCode banner();
  PetscErrorCode progress(bool force);
  // The run loop's parts (loop.cpp), in the order of a step.
  PetscErrorCode start_run(double eps);
  void install_stop_signals();
  PetscErrorCode explicit_bound(double *bound);
  PetscErrorCode finish_step(const StepRequest &req, const StepResult &res);
  PetscErrorCode reorganise_after_step(bool switch_updates, double eps);
  PetscErrorCode outputs_after_step(double eps, double step_start, bool *stopped);
  PetscErrorCode check_particles(const std::vector<ParticleInit> &p);
  PetscErrorCode update_switches(double dt);
  /// Calls fn(view) with a view of the owned particles (swarm fields, state unpacked first).
  template <class F> PetscErrorCode with_view(F &&fn);
  PetscErrorCode write_timeseries();

  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
  const Config &cfg_;
  const Scene &scene_;
  Box box_;
  Domain dom_;
  Particles parts_;
  Hydro<D> hydro_;
  std::unique_ptr<Stepper> stepper_; // the integrator, behind the run loop's one interface
  TsStepper *tss_ = nullptr;         // the stepper, when it is a PETSc TS (-integrator ts)
  SundialsStepper *sun_ = nullptr;   // ... when it is SUNDIALS (-integrator arkode|cvode)
  TS ts() const { return stepper_ ? stepper_->ts() : nullptr; }
  std::unique_ptr<IIRun<D>> ii_; // -velocity_separation ii
  bool kdk_ = false, ii_in_rhs_ = false;
  bool ii_failure_warned_ = false; // -ii_on_divergence continue: said once
  Vec U_ = nullptr, F_ = nullptr;
  double dt_body_ = std::numeric_limits<double>::infinity(); // force bound including gravity
  // Scales of the adaptive integrators' absolute tolerances (-ts_atol, -arkode_atol, -cvode_atol):
  // positions by the mean support radius L, velocities by V = sqrt(<v^2> + gamma (gamma - 1) <u>)
  // (mass-weighted), internal energies by V^2, so that the tolerances do not depend on the units.
  // Fixed at t = 0 and carried by restarts.
  double tol_scale_[3] = {0, 0, 0};
  PetscErrorCode measure_tolerance_scales();
  PetscErrorCode tolerance_vector(double atol, Vec *out) const;
  bool body_ = false;
  int n_ = 0;
  PetscInt n_total_ = 0;
  double t_ = 0, dt_ = 0, t_end_ = 0, t_last_eval_ = 0, t_prev_eval_ = 0;
  long long step_ = 0, rhs_evals_ = 0;
  long long redo_total_ = 0,
            density_total_ = 0; // particles that failed the H guess / all, over the evaluations
  int snapshot_index_ = 0;
  double next_output_ = 0, next_diag_ = 0, dt_adapt_ = 0;
  bool restarted_ = false, restart_kdk_valid_ = false;
  long long step0_ = 0; // step the run (or the restarted segment) began at
  double t_start_ = 0;
  long long rhs0_ = 0;
  double last_checkpoint_ = 0;
  std::vector<std::string> checkpoints_; // written this run, oldest first (the last two are kept)
  bool series_header_ = false;
  double L0_[3] = {0, 0, 0};
  Totals initial_;
  double max_energy_drift_ = 0;
  // -eos_ambient_pressure: the largest fraction of particles with P < P_b seen (P - P_b < 0 there:
  // SPH's tensile instability) and the first diagnostics time any had it (-1: never)
  double ambient_tension_max_ = 0, ambient_tension_time_ = -1;
  double wall_start_ = 0, wall_setup_ = 0, last_progress_ = 0;
  double time_output_ = 0, time_rhs_ = 0, time_rebuild_ = 0, time_migrate_ = 0, bytes_output_ = 0;
  int migrations_ = 0, rebalances_ = 0;
  std::vector<std::string> state_fields_; // scalar state blocks after u in the Vec (alpha, alpha_diff)
  int block(int k) const { return (2 * D + 1 + k) * n_; } // offset of state block k
  int state_size() const { return (2 * D + 1 + static_cast<int>(state_fields_.size())) * n_; }
  double cell_hint_ = 0, imbalance_ = 1.0, imbalance_max_ = 1.0;
  long long n_fixed_ = 0;
  std::string dt_reason_ = "cfl";
  Json errors_ = Json::object();
};

template <int D> template <class F> PetscErrorCode Simulation<D>::with_view(F &&fn) {
  PetscFunctionBeginUser;
  PetscCall(unpack());
  double *px, *pv, *m, *u, *rho, *P, *H, *fx, *al = nullptr;
  std::int64_t *id;
  PetscCall(parts_.get(field::coordinates, &px));
  PetscCall(parts_.get(field::velocity, &pv));
  PetscCall(parts_.get(field::mass, &m));
  PetscCall(parts_.get(field::u, &u));
  PetscCall(parts_.get(field::rho, &rho));
  PetscCall(parts_.get(field::pressure, &P));
  PetscCall(parts_.get(field::H, &H));
  PetscCall(parts_.get(field::fixed, &fx));
  PetscCall(parts_.get_ids(&id));
  if (parts_.has(field::alpha)) PetscCall(parts_.get(field::alpha, &al));
  ParticleView view;
  view.dim = D, view.n = n_, view.x = px, view.v = pv, view.m = m, view.u = u, view.rho = rho, view.P = P;
  view.H = H, view.fixed = fx, view.id = id, view.alpha = al;
  double *fluid = nullptr; // mass-matrix form: the state holds V, the diagnostics want u = S V
  if (cfg_.ii && cfg_.ii_mass_matrix) {
    PetscCall(parts_.get(field::ii_velocity, &fluid));
    view.v = fluid;
  }
  PetscErrorCode ierr = fn(view);
  if (fluid) PetscCall(parts_.restore(field::ii_velocity, &fluid));
  if (al) PetscCall(parts_.restore(field::alpha, &al));
  PetscCall(parts_.restore_ids(&id));
  PetscCall(parts_.restore(field::fixed, &fx));
  PetscCall(parts_.restore(field::H, &H));
  PetscCall(parts_.restore(field::pressure, &P));
  PetscCall(parts_.restore(field::rho, &rho));
  PetscCall(parts_.restore(field::u, &u));
  PetscCall(parts_.restore(field::mass, &m));
  PetscCall(parts_.restore(field::velocity, &pv));
  PetscCall(parts_.restore(field::coordinates, &px));
  PetscCall(ierr);
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace run_detail
} // namespace sph
