#pragma once
// Run configuration: every choice of a run, read from the PETSc options database (DESIGN §10).
// The scene is read first; it supplies the defaults of everything else, which options then override.
#include "sph/common.hpp"
#include <memory>
#include <string>
#include <vector>

#include "sph/kernel.hpp"
#include "sph/regularise.hpp"
#include "sph/simd.hpp"
#include "sph/conduction_module.hpp"
#include "sph/formulation_module.hpp"
#include "sph/gravity_module.hpp"
#include "sph/switch_module.hpp"
#include "sph/viscosity_module.hpp"

namespace sph {

// Kernel gradient of the pressure force: the kernel's own, or linearly corrected by the inverse of the
// per-particle moment matrix (METHODS §3, -sph_gradient corrected), optionally projected on x_ij.
enum class GradientType { Kernel, Corrected, CorrectedCentral };
/// How each evaluation predicts H before the density pass's Newton check (-sph_h_predict).
enum class HPredict { Reversed, NumberDensity, None };
enum class IntegratorKind { TS, Arkode, Cvode };

/// Geometry of the global box: per axis its lower corner, length and boundary kind.
/// Axes beyond the dimension are unused (length 1, periodic) so loops can run over 3 axes.
struct Box {
  /// Periodic; Mirror: a reflecting wall made of mirror ghosts; Open: no ghosts (a scene closes
  /// such an axis with layers of fixed boundary particles).
  enum class Boundary { Periodic, Mirror, Open };
  double lo[3] = {0, 0, 0};
  double length[3] = {1, 1, 1};
  Boundary boundary[3] = {Boundary::Periodic, Boundary::Periodic, Boundary::Periodic};
  bool periodic(int d) const { return boundary[d] == Boundary::Periodic; }
  bool mirror(int d) const { return boundary[d] == Boundary::Mirror; }
  double hi(int d) const { return lo[d] + length[d]; }
};

/// Defaults a scene chooses before the options are read (options override every one of them).
struct SceneDefaults {
  int dim = 3;
  int resolution = 32;
  double gamma = 5.0 / 3.0;
  double t_end = 0.2;
  double output_interval = 0.0; // 0: write only the initial and final snapshots
  double diagnostics_interval = 0.0; // time-series rows (0: first and last only)
  AVType av_type = AVType::Monaghan97;
  double av_alpha = 1.0;
  AVSwitch av_switch = AVSwitch::Balsara;
  double h_tolerance = 1e-4;
  double h_max = 0.0; // 0: unlimited
  Formulation formulation = Formulation::SSPH;
  ACType ac_type = ACType::None;
  KernelType kernel = KernelType::M4;
  double eta = 1.2348;
  // physics the scene needs (DESIGN §6): body force and equation of state
  Gravity gravity = Gravity::None;
  double gravity_g[3] = {0, 0, 0};
  double gravity_mass = 1.0, gravity_softening = 0.0;
  double gravity_centre[3] = {0, 0, 0};
  // > 0: uniform gravity of this magnitude down the last axis (set once -dim is known)
  double gravity_down = 0;
  bool isothermal = false;
  double cfl = 0.1;
  // the unit system the scene's numbers are in: cm, g and s per code unit (an IC file's /Units)
  double units_cgs[3] = {1, 1, 1};
};

class Scene;

struct Config {
  // scene
  std::string scene = "sod";
  std::string scene_variant;
  int dim = 3;
  int resolution = 32;
  double gamma = 5.0 / 3.0;
  double scene_velocity[3] = {0, 0, 0}; // bulk velocity added to every particle (Galilean tests)
  double scene_amplitude = -1;          // scene-specific amplitude (shear: A); < 0: the scene default
  double scene_width = -1;              // scene-specific width (ring: Gaussian width w; annulus: edge taper); < 0: the scene default
  // Scene parameters a scene declares it reads (Scene::parameters()); < 0 or unset: the scene's own.
  double scene_contrast = -1;           // density ratio (contact, square: dense/outer)
  double scene_pressure = -1;           // base pressure (uniform, contact; sedov, noh: the background)
  double scene_energy = -1;             // injected energy (sedov)
  double scene_left[3] = {1, 1, 0};     // sod: rho, P, vx of the left state
  double scene_right[3] = {0.125, 0.1, 0}; // sod: rho, P, vx of the right state
  std::vector<std::string> scene_parameters_set; // which of these the options set
  double scene_jitter = 0;              // random displacement of every free particle, in units of 1/resolution
  int scene_seed = 1;                   // seed of that displacement (a function of seed, ID and axis only)
  std::string scene_arrangement = "lattice"; // lattice | glass | random (include/sph/arrangement.hpp)
  std::string scene_glass;              // the glass tile of -scene_arrangement glass (scripts/make_glass)
  // formulation and kernel
  Formulation formulation = Formulation::SSPH;
  KernelType kernel = KernelType::M4;
  double eta = 1.2348;
  double h_tolerance = 1e-4; // as SWIFT and Phantom; scenes with tiny-amplitude waves ask for less
  HPredict h_predict = HPredict::NumberDensity; // -sph_h_predict: reversed | number_density | none
  double h_max = 0.0;       // 0: unlimited (bounded by the halo depth)
  double cell_factor = 1.0; // cell-list edge relative to the typical support radius
  simd::Path simd = simd::Path::Auto; // -sph_simd: the pair-selection kernels (never changes a result)
  GradientType gradient = GradientType::Kernel; // -sph_gradient: kernel | corrected | corrected_central
  Regularise regularise = Regularise::None; // -sph_regularise: none | zero_mean | shift (sph/regularise.hpp)
  double regularise_strength = 0.05;        // -sph_regularise_strength: kappa
  double regularise_range = 1.0;            // -sph_regularise_range: q_c, in mean spacings
  double regularise_speed = 0.0;            // -sph_regularise_speed: V (0: the pressure's scale)
  double gradient_isotropy = 0.5; // full correction where lambda_min(M)/mean >= this, none below half of it
  // dissipation
  AVType av_type = AVType::Monaghan97;
  double av_alpha = 1.0;
  double av_beta = 3.0;
  AVSwitch av_switch = AVSwitch::Balsara;
  double balsara_epsilon = 1e-4;
  // time-dependent switches (METHODS §4.4-4.6, §4.9): alpha bounds, decay constant, initial value
  double av_alpha_min = 0.0, av_alpha_max = 2.0;
  double av_decay = 0.05;        // l of CD/SPHENIX, sigma of Morris-Monaghan, l of the compression switch
  double av_alpha_initial = 0.1;
  bool av_directional = false;       // compression switch: viscosity along the compression axis only
  bool av_torque_correction = true;  // ... with its directional pair force projected on x_ij (central)
  // -av_reconstruct linear | linear_approaching: the pair viscosity sees the velocities reconstructed to
  // the pair midpoint with the matrix-corrected gradients and a van Leer limiter (not in METHODS; README).
  // linear (av_reconstruct_receding): every pair whose reconstructed velocities approach is damped;
  // linear_approaching: only approaching pairs, at most av_reconstruct_cap times their approach speed.
  bool av_reconstruct = false, av_reconstruct_receding = false;
  double av_reconstruct_cap = 1.0;
  double compression_epsilon = 0.01; // eps c/H floor in the compression indicator
  double compression_on = 2.0, compression_off = 1.0, mach_on = 0.1, mach_off = 0.03;
  // artificial conduction (METHODS §4.7)
  ACType ac_type = ACType::None;
  double ac_alpha = 1.0;                  // Price (2008) alpha_u; SPHENIX initial alpha_D
  double ac_beta = 1.0, ac_alpha_max = 1.0; // SPHENIX beta_D and alpha_D,max
  // equation of state: ideal gas P = (gamma - 1) rho u, c^2 = gamma P / rho; isothermal keeps u
  // fixed (du/dt = 0) with c^2 = P / rho = (gamma - 1) u
  bool isothermal = false;
  // ambient pressure P_b: the momentum equation feels P - P_b (a uniform external pressure that
  // confines an isolated body of gas, or removes a background); u keeps the full P dV work, and
  // P_b V (V = sum m / rho) joins the energy budget as the work against the ambient medium
  double ambient_pressure = 0.0;
  bool rotation_equilibrium = false; // discs: v_phi from the measured radial acceleration at t = 0
  // body forces (a module: off unless a scene or -gravity asks)
  Gravity gravity = Gravity::None;
  double gravity_g[3] = {0, 0, 0};            // uniform: acceleration vector
  double gravity_mass = 1.0;                  // point: G M
  double gravity_centre[3] = {0, 0, 0};       // point: position of the mass
  double gravity_softening = 0.0;             // point: Plummer softening length
  // Imaeda-Inutsuka velocity separation (METHODS §5): the fluid velocity is the kernel-smoothed
  // particle velocity; particle velocities from a regularised least-squares solve (KSP prefix ii_)
  bool ii = false;                       // -velocity_separation ii
  int ii_level = 0;                      // 0: positions frozen at the predictor
  bool ii_mass_matrix = false;           // -ii_form mass_matrix (version B) instead of filter (A)
  double ii_lambda = 1e-2;               // Tikhonov weight
  // -ii_lambda_mode compression: lambda_i = lambda + (ii_lambda_compression - lambda) xi_i with the
  // compression fraction xi_i = |div u| / (|div u| + |curl u| + 1e-8 c/H) (METHODS §5.5 (3))
  bool ii_lambda_local = false;
  double ii_lambda_compression = 10.0;
  bool ii_assembled = false;             // -ii_operator assembled (MPIAIJ) instead of shell
  std::string ii_preconditioner = "petsc"; // petsc (-ii_pc_type) | neumann | chebyshev
  int ii_poly_degree = 3;                // terms of the Neumann / Chebyshev polynomial
  std::string ii_initial_guess = "u";    // u | previous | zero | perturbed
  bool ii_thermal_particle = false;      // -ii_thermal particle: compression work along the particle paths (V)
  bool ii_continue_on_divergence = false; // -ii_on_divergence continue: count a failed solve and go on
  // time integrator (DESIGN §7)
  IntegratorKind integrator = IntegratorKind::TS;
  std::string arkode_method = "erk";          // erk | dirk | imex
  std::string arkode_erk_table, arkode_dirk_table; // SUNDIALS table names (empty: default of the method)
  double arkode_rtol = 1e-6, arkode_atol = 1e-9;
  bool arkode_fixed_step = false;             // take the CFL/energy/force step, no error control
  std::string cvode_method = "bdf";           // bdf | adams
  double cvode_rtol = 1e-6, cvode_atol = 1e-9;
  int cvode_max_order = 0;                    // 0: CVODE's default (5 BDF, 12 Adams)
  double ts_dt_min = 0.0;                     // stop with a diagnostic if the step falls below this
  double ts_fixed_dt = 0.0;                   // > 0: this step instead of the CFL/energy/force bounds
  // -ts_type kdk_block (individual power-of-two steps): the Saitoh-Makino limiter (a particle's step at
  // most 2^L times its neighbours'; < 0 off), the deepest level below a cycle, the longest step
  PetscInt block_limiter = 1, block_levels = 40;
  bool block_steps = false;  // -integrator ts -ts_type kdk_block
  double block_dt_max = 0.0; // 0: a cycle runs to the next output or end time
  // time stepping
  double cfl = 0.1;
  double cfl_energy = 0.3; // energy criterion C_u (0: off)
  double cfl_force = 0.25; // force criterion C_a (0: off)
  double relax_damping = 0; // > 0: glass relaxation, a -= v / relax_damping and du/dt = 0 (scripts/make_glass)
  bool relax_fire = false;          // glass relaxation by FIRE (sph/fire.hpp), du/dt = 0
  double relax_fire_max_step = 4;   // FIRE's largest step, in explicit bounds
  double relax_fire_tolerance = 0;  // > 0: end the run when the rms acceleration is below it
  bool relaxing() const { return relax_damping > 0 || relax_fire; }
  double t_end = 0.2;
  int max_steps = -1;
  // output
  std::string output_dir;
  double output_interval = 0.0;
  double diagnostics_interval = 0.0;
  bool output_single = false;
  int output_compression = 0;       // gzip level of the snapshot datasets (0: none)
  // The unit system the snapshots declare (/Units): cm, g and s per code unit. The code computes in
  // code units whatever these are; an IC file's /Units are the default, -units_*_cgs override them.
  double units_cgs[3] = {1, 1, 1};
  std::string restart;              // -restart snap.h5: resume the run stored in that snapshot
  double checkpoint_interval = 0.0; // wall-clock seconds between checkpoints (0: none); the last two are kept
  double wall_time_limit = 0.0;     // stop with a checkpoint before this many wall-clock seconds (0: none)
  double progress_interval = 2.0;
  // run control
  int bench_rhs = 0;       // >0: evaluate the RHS this many times on the initial state, report, stop
  bool check_counts = false; // verify the global particle count after every migrate
  bool check_memory = true;  // refuse a scene whose particle count cannot fit the ranks' memory
  long long test_nan_step = -1, test_nan_id = -1; // -test_inject_nan STEP,ID (test hook; -1: off)
  bool test_block_frame = false;                  // -test_block_frame (test hook)
  int sort_interval = 25;    // steps between physical reorderings of the particles by cell
  int balance_interval = 50; // steps between load-balancing of the ownership ranges (0: never)
  double halo_skin = 0.3;    // migration skin relative to the support-radius bound (several ranks)
  double balance_threshold = 1.05; // rebalance only if max/mean particles per rank exceeds this
  bool help = false;

  /// Reads every option (collective; identical on all ranks). Unknown values are errors that name
  /// the option and list the valid choices.
  PetscErrorCode from_options(MPI_Comm comm);

  double target_neighbours() const { return sph::target_neighbours(kernel, dim, eta); }
  /// Every effective setting as (option name without '-', value), defaults included: what
  /// from_options read, recorded by the option readers themselves (no second list to keep in step).
  std::vector<std::pair<std::string, std::string>> as_pairs() const;

private:
  /// What from_options read: (option name without '-', value), in the order read.
  std::vector<std::pair<std::string, std::string>> settings_;
};

/// The particle fields of the run's modules: its switch's, its conduction's and its formulation's.
std::vector<SwitchModule::Field> module_fields(const Config &c);
const char *formulation_name(Formulation f);
const char *av_type_name(AVType t);
const char *av_switch_name(AVSwitch s);
const char *ac_type_name(ACType t);
const char *gradient_name(GradientType g);
const char *h_predict_name(HPredict p);
const char *integrator_name(IntegratorKind k);
/// Valid SUNDIALS Butcher-table names (ERK or DIRK), with the ARKODE_ prefix.
const std::vector<std::string> &erk_table_names();
const std::vector<std::string> &dirk_table_names();
/// Whether alpha is a per-particle state variable (time-dependent switches).
inline bool alpha_is_state(AVSwitch s) { return switch_module(s).alpha_state; }

/// Matches value against choices; on failure raises a PETSc user error naming the option.
PetscErrorCode choose(MPI_Comm comm, const char *option, const std::string &value,
                      const std::vector<std::string> &choices, int *index);

} // namespace sph
