#pragma once
// Scenes (DESIGN §6): each provides its box, boundaries, initial conditions, gamma, end time, the
// physics it needs and, where one exists, its exact solution. Scenes live in a name registry.
#include "sph/common.hpp"

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "sph/config.hpp"
#include "sph/json.hpp"

namespace sph {

/// One particle as a scene creates it. H is a first guess of the support radius (the density
/// pass converges it); a scene that knows its local spacing dx passes gamma_K * eta * dx.
struct ParticleInit {
  double x[3] = {0, 0, 0};
  double v[3] = {0, 0, 0};
  double m = 0, u = 0, H = 0;
  std::int64_t id = 0;
  bool fixed = false; // a boundary particle: takes part in the sums but never moves
};

/// Read-only view of the owned particles at the end of a run, for scene diagnostics.
struct ParticleView {
  int dim = 0;
  int n = 0;
  const double *x = nullptr; // n*dim, interleaved
  const double *v = nullptr; // n*dim
  const double *m = nullptr, *u = nullptr, *rho = nullptr, *P = nullptr, *H = nullptr;
  const double *alpha = nullptr; // per-particle viscosity alpha (time-dependent switches), or nullptr
  const double *fixed = nullptr; // 1 for boundary particles
  const std::int64_t *id = nullptr;
};

/// One row of a scene's time series: (column name, value).
using SeriesRow = std::vector<std::pair<std::string, double>>;

using Emit = std::function<void(const ParticleInit &)>;

class Scene {
public:
  virtual ~Scene() = default;
  virtual const char *name() const = 0;
  virtual const char *description() const = 0;
  /// Defaults that options override (dimension, resolution, gamma, end time, dissipation).
  virtual SceneDefaults defaults(const std::string &variant) const = 0;
  /// Variants accepted by -scene_variant (empty: none). The first one is the default.
  virtual std::vector<std::string> variants() const { return {}; }
  /// Validates scene-specific settings (e.g. supported dimensions); user errors name the option.
  virtual PetscErrorCode check(MPI_Comm comm, const Config &cfg) const;
  virtual Box box(const Config &cfg) const = 0;
  /// Emits the initial condition: every particle (each rank keeps those it owns), or, for a
  /// distributed() scene, this rank's share of them (migrated to their owners afterwards).
  virtual void generate(const Config &cfg, const Box &box, const Emit &emit) const = 0;
  /// Whether the scene places its particles on lattice sites that -scene_arrangement glass|random may
  /// move (include/sph/arrangement.hpp); scenes that place them otherwise refuse those arrangements.
  virtual bool arranges() const { return false; }
  /// The scene parameters it reads (-scene_contrast, -scene_pressure, -scene_energy, -scene_left,
  /// -scene_right); setting one it does not read is refused.
  virtual std::vector<std::string> parameters() const { return {}; }
  /// Whether it takes -scene_velocity: a bulk velocity added to every free particle (Galilean tests),
  /// with its diagnostics measured in the moving frame.
  virtual bool boosts() const { return false; }
  /// Whether generate() emits a disjoint per-rank share instead of the whole set (file input).
  virtual bool distributed() const { return false; }
  /// Whether the code sets each particle's rotation about the point mass from its measured
  /// radial acceleration at t = 0 (v_phi^2 = -r a_r: centrifugal balance with the SPH pressure
  /// force as the code computes it, not the continuum one). Discs and rings ask for it.
  virtual bool rotation_equilibrium() const { return false; }
  /// Adds error norms against the exact solution to `errors` (collective over comm).
  virtual PetscErrorCode diagnostics(MPI_Comm comm, const Config &cfg, const Box &box,
                                     const ParticleView &p, double t, Json &errors) const;
  /// Appends the scene's time-series columns at time t (collective; every rank gets the values).
  virtual PetscErrorCode timeseries(MPI_Comm comm, const Config &cfg, const Box &box, const ParticleView &p,
                                    double t, SeriesRow &row) const;
  /// What the scene accumulates over the run's samples for its summary (survival times, maxima, fit
  /// sums): named scalars, the same on every rank, given as pointers to the scene's own members.
  virtual std::vector<std::pair<std::string, double *>> history_fields() const { return {}; }
  /// Their values, which restartable snapshots store, and their restoration on -restart (get(name,
  /// fallback); absent ones keep their value), so that a restarted run's summary is the uninterrupted one's.
  std::vector<std::pair<std::string, double>> history() const;
  void restore_history(const std::function<double(const std::string &, double)> &get) const;
};

/// Initial conditions read from a GADGET/SWIFT-layout HDF5 file (-ic path).
std::unique_ptr<Scene> make_file_scene();
/// The contact-discontinuity, shear and shock scenes of METHODS §6 (scenes.cpp).
std::unique_ptr<Scene> make_square_scene();
std::unique_ptr<Scene> make_kh_scene();
std::unique_ptr<Scene> make_gresho_scene();
std::unique_ptr<Scene> make_sedov_scene();
std::unique_ptr<Scene> make_noh_scene();
std::unique_ptr<Scene> make_shear_scene();
std::unique_ptr<Scene> make_blob_scene();
std::unique_ptr<Scene> make_contact_scene();
/// The scenes with external gravity (scenes_gravity.cpp).
std::unique_ptr<Scene> make_ring_scene();
std::unique_ptr<Scene> make_atmosphere_scene();
std::unique_ptr<Scene> make_rt_scene();

/// Sums over the owned particles of a view, reduced over comm (helpers for scene diagnostics).
PetscErrorCode global_sum(MPI_Comm comm, double *values, int n);
PetscErrorCode global_max(MPI_Comm comm, double *values, int n);

/// The scene registered under name, or nullptr.
std::unique_ptr<Scene> make_scene(const std::string &name);
/// Names of all registered scenes, in registry order.
std::vector<std::string> scene_names();

/// Support-radius guess for a particle of local lattice spacing dx.
double support_guess(const Config &cfg, double dx);

/// SplitMix64's finaliser of z as a number in [0, 1) (the mixing step of hash_uniform).
double mix_uniform(std::uint64_t z);
/// Deterministic per-id pseudo-random number in [0, 1) (SplitMix64), identical on every rank.
double hash_uniform(std::uint64_t id, std::uint64_t stream);

/// The first sample time from which a criterion holds at every sample for at least `span`, or up to
/// the last sample; -1 if there is none. A criterion met at isolated samples only (one particle's
/// transient) is not counted. Fed sample by sample (times increasing); its state is two numbers.
struct SustainedBreak {
  double run_start = -1; // first sample of the current run of samples that meet the criterion
  double found = -1;     // start of the first run that lasted `span`
  void add(double t, bool broken, double span) {
    if (!broken) {
      run_start = -1;
      return;
    }
    if (run_start < 0) run_start = t;
    if (found < 0 && t - run_start >= span) found = run_start;
  }
  double time() const { return found >= 0 ? found : run_start; }
};

} // namespace sph
