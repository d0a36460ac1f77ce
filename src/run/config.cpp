#include "sph/config.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>

#include "sph/arrangement.hpp"
#include "sph/scene.hpp"

namespace sph {

const char *formulation_name(Formulation f) { return formulation_module(f).name; }

std::vector<SwitchModule::Field> module_fields(const Config &c) {
  std::vector<SwitchModule::Field> all;
  for (const auto *fields : {&switch_module(c.av_switch).fields, &conduction_module(c.ac_type).fields,
                             &formulation_module(c.formulation).fields})
    all.insert(all.end(), fields->begin(), fields->end());
  return all;
}
const char *av_type_name(AVType t) { return viscosity_module(t).name; }
const char *av_switch_name(AVSwitch s) { return switch_module(s).name; }
const char *ac_type_name(ACType t) { return conduction_module(t).name; }
const char *gradient_name(GradientType g) {
  return g == GradientType::Kernel ? "kernel" : g == GradientType::Corrected ? "corrected" : "corrected_central";
}
static const std::vector<std::string> kHPredictNames = {"reversed", "number_density", "none"};
const char *h_predict_name(HPredict p) { return kHPredictNames[static_cast<int>(p)].c_str(); }

const char *integrator_name(IntegratorKind k) {
  return k == IntegratorKind::TS ? "ts" : k == IntegratorKind::Arkode ? "arkode" : "cvode";
}
const std::vector<std::string> &erk_table_names() {
  static const std::vector<std::string> v = {
      "ARKODE_HEUN_EULER_2_1_2", "ARKODE_BOGACKI_SHAMPINE_4_2_3", "ARKODE_ARK324L2SA_ERK_4_2_3",
      "ARKODE_ZONNEVELD_5_3_4", "ARKODE_ARK436L2SA_ERK_6_3_4", "ARKODE_SAYFY_ABURUB_6_3_4",
      "ARKODE_CASH_KARP_6_4_5", "ARKODE_FEHLBERG_6_4_5", "ARKODE_DORMAND_PRINCE_7_4_5",
      "ARKODE_ARK548L2SA_ERK_8_4_5", "ARKODE_VERNER_8_5_6", "ARKODE_FEHLBERG_13_7_8", "ARKODE_KNOTH_WOLKE_3_3",
      "ARKODE_ARK437L2SA_ERK_7_3_4", "ARKODE_ARK548L2SAb_ERK_8_4_5"};
  return v;
}
const std::vector<std::string> &dirk_table_names() {
  static const std::vector<std::string> v = {
      "ARKODE_SDIRK_2_1_2", "ARKODE_BILLINGTON_3_3_2", "ARKODE_TRBDF2_3_3_2", "ARKODE_KVAERNO_4_2_3",
      "ARKODE_ARK324L2SA_DIRK_4_2_3", "ARKODE_CASH_5_2_4", "ARKODE_CASH_5_3_4", "ARKODE_SDIRK_5_3_4",
      "ARKODE_KVAERNO_5_3_4", "ARKODE_ARK436L2SA_DIRK_6_3_4", "ARKODE_KVAERNO_7_4_5", "ARKODE_ARK548L2SA_DIRK_8_4_5",
      "ARKODE_ARK437L2SA_DIRK_7_3_4", "ARKODE_ARK548L2SAb_DIRK_8_4_5", "ARKODE_ESDIRK324L2SA_4_2_3",
      "ARKODE_ESDIRK325L2SA_5_2_3", "ARKODE_ESDIRK32I5L2SA_5_2_3", "ARKODE_ESDIRK436L2SA_6_3_4",
      "ARKODE_ESDIRK43I6L2SA_6_3_4", "ARKODE_QESDIRK436L2SA_6_3_4", "ARKODE_ESDIRK437L2SA_7_3_4",
      "ARKODE_ESDIRK547L2SA_7_4_5", "ARKODE_ESDIRK547L2SA2_7_4_5"};
  return v;
}

static std::string join(const std::vector<std::string> &v) {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) s += (i ? " " : "") + v[i];
  return s;
}

std::vector<std::pair<std::string, std::string>> Config::as_pairs() const { return settings_; }

namespace {
/// The settings read so far by from_options, in the order read (each option once, its last value):
/// every option helper below records what it read, so summary and snapshot list every setting
/// without a second list of the options to keep in step with the reads.
std::vector<std::pair<std::string, std::string>> *g_read = nullptr;
std::string number(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}
void record(const char *opt, const std::string &value) {
  if (!g_read) return;
  const std::string name = opt[0] == '-' ? opt + 1 : opt;
  for (auto &kv : *g_read)
    if (kv.first == name) {
      kv.second = value;
      return;
    }
  g_read->emplace_back(name, value);
}
} // namespace

PetscErrorCode choose(MPI_Comm comm, const char *option, const std::string &value,
                      const std::vector<std::string> &choices, int *index) {
  PetscFunctionBeginUser;
  for (size_t i = 0; i < choices.size(); ++i)
    if (value == choices[i]) {
      *index = static_cast<int>(i);
      PetscFunctionReturn(PETSC_SUCCESS);
    }
  SETERRQ(comm, PETSC_ERR_USER, "%s '%s' is not one of: %s", option, value.c_str(), join(choices).c_str());
}

namespace {
/// Reads a string option whose help text lists the choices, and maps it to an index.
PetscErrorCode choice_option(PetscOptionItems *PetscOptionsObject, MPI_Comm comm, const char *opt,
                             const char *help, const std::vector<std::string> &choices, int *index) {
  PetscFunctionBeginUser;
  char buf[256];
  PetscBool set;
  const std::string full = std::string(help) + " (" + join(choices) + ")";
  PetscCall(PetscStrncpy(buf, choices[*index].c_str(), sizeof buf));
  PetscCall(PetscOptionsString(opt, full.c_str(), "", buf, buf, sizeof buf, &set));
  PetscCall(choose(comm, opt, buf, choices, index));
  record(opt, choices[*index]);
  PetscFunctionReturn(PETSC_SUCCESS);
}
/// A two-valued choice {off, on} read into a bool (true for the second name).
PetscErrorCode choice_flag(PetscOptionItems *PetscOptionsObject, MPI_Comm comm, const char *opt, const char *help,
                           const std::vector<std::string> &off_on, bool *value) {
  PetscFunctionBeginUser;
  int index = *value ? 1 : 0;
  PetscCall(choice_option(PetscOptionsObject, comm, opt, help, off_on, &index));
  *value = index == 1;
  PetscFunctionReturn(PETSC_SUCCESS);
}
/// The named unit systems of -units: cm, g and s per code unit. astro is SWIFT's and GADGET's usual one:
/// kpc (IAU 2015: 1 pc = 648000/pi au, 1 au = 1.495978707e13 cm), 1e10 solar masses (1.98841e33 g, the
/// IAU 2015 nominal GM_sun over CODATA 2018's G) and km/s, so the time unit is kpc / (km/s) = 0.978 Gyr.
struct UnitSystem {
  const char *name;
  double cgs[3];
};
constexpr double kKpcCm = 3.0856775814913673e21;
const UnitSystem kUnitSystems[] = {
    {"cgs", {1.0, 1.0, 1.0}}, {"si", {1e2, 1e3, 1.0}}, {"astro", {kKpcCm, 1.98841e43, kKpcCm / 1e5}}};
/// -units NAME sets all three factors at once (default "file": the IC file's /Units, else 1); the
/// -units_*_cgs options read after it change single factors.
PetscErrorCode read_unit_system(PetscOptionItems *PetscOptionsObject, MPI_Comm comm, double units_cgs[3]) {
  PetscFunctionBeginUser;
  std::vector<std::string> names = {"file"};
  for (const auto &u : kUnitSystems) names.push_back(u.name);
  int index = 0;
  PetscCall(choice_option(PetscOptionsObject, comm, "-units",
                          "Unit system the snapshots declare (file: the IC file's, else cgs)", names, &index));
  if (index > 0)
    for (int k = 0; k < 3; ++k) units_cgs[k] = kUnitSystems[index - 1].cgs[k];
  PetscFunctionReturn(PETSC_SUCCESS);
}
enum class ValueKind { Real, Int, Bool };
/// Rejects an option given without its value (a flag may stand alone: true) or with a value PETSc cannot
/// parse, naming the option: PETSc ignores a missing value and its own message ("Input string abc has no
/// numeric value") does not say which option. An array's components are checked one by one and counted.
PetscErrorCode check_value(PetscOptionItems *PetscOptionsObject, const char *opt, ValueKind kind,
                           int *components = nullptr) {
  PetscFunctionBeginUser;
  const MPI_Comm comm = PetscOptionsObject->comm;
  const char *value = nullptr;
  PetscBool set = PETSC_FALSE;
  if (components) *components = 0;
  PetscCall(PetscOptionsFindPair(PetscOptionsObject->options, PetscOptionsObject->prefix, opt, &value, &set));
  if (!set || (kind == ValueKind::Bool && (!value || !*value))) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCheck(value && *value, comm, PETSC_ERR_USER, "%s: missing value", opt);
  const char *what = kind == ValueKind::Real  ? "a number"
                     : kind == ValueKind::Int ? "an integer"
                                              : "true or false";
  std::stringstream all(value);
  std::string item;
  int n = 0;
  while (std::getline(all, item, components ? ',' : '\0')) {
    PetscErrorCode e;
    PetscReal r;
    PetscInt i;
    PetscBool b;
    PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, nullptr)); // PETSc's parser, silenced
    e = item.empty()              ? PETSC_ERR_USER
        : kind == ValueKind::Real ? PetscOptionsStringToReal(item.c_str(), &r)
        : kind == ValueKind::Int  ? PetscOptionsStringToInt(item.c_str(), &i)
                                  : PetscOptionsStringToBool(item.c_str(), &b);
    PetscCall(PetscPopErrorHandler());
    if (components)
      PetscCheck(!e, comm, PETSC_ERR_USER, "%s %s: component %d is not %s", opt, value, n, what);
    else
      PetscCheck(!e, comm, PETSC_ERR_USER, "%s %s: not %s", opt, value, what);
    ++n;
  }
  if (components) *components = n;
  PetscFunctionReturn(PETSC_SUCCESS);
}
} // namespace

/// Reads an integer option.
PetscErrorCode int_option(PetscOptionItems *PetscOptionsObject, const char *opt, const char *help,
                          const char *man, PetscInt *value) {
  PetscFunctionBeginUser;
  PetscCall(check_value(PetscOptionsObject, opt, ValueKind::Int));
  PetscCall(PetscOptionsInt(opt, help, man, *value, value, nullptr));
  record(opt, std::to_string(*value));
  PetscFunctionReturn(PETSC_SUCCESS);
}
/// Reads a boolean option into a bool.
PetscErrorCode bool_option(PetscOptionItems *PetscOptionsObject, const char *opt, const char *help, bool *value) {
  PetscFunctionBeginUser;
  PetscCall(check_value(PetscOptionsObject, opt, ValueKind::Bool));
  PetscBool b = *value ? PETSC_TRUE : PETSC_FALSE;
  PetscCall(PetscOptionsBool(opt, help, "", b, &b, nullptr));
  *value = b == PETSC_TRUE;
  record(opt, *value ? "true" : "false");
  PetscFunctionReturn(PETSC_SUCCESS);
}
/// Reads a real option (or an array of n reals) and rejects a value that is not a finite number
/// (PETSc parses "nan" and "inf"): every real option goes through one of these two.
PetscErrorCode finite_real(PetscOptionItems *PetscOptionsObject, MPI_Comm comm, const char *opt,
                           const char *help, const char *man, PetscReal cur, PetscReal *value, bool *given) {
  PetscFunctionBeginUser;
  PetscBool set = PETSC_FALSE;
  PetscCall(check_value(PetscOptionsObject, opt, ValueKind::Real));
  PetscCall(PetscOptionsReal(opt, help, man, cur, value, &set));
  PetscCheck(!set || std::isfinite(*value), comm, PETSC_ERR_USER, "%s %g: must be a finite number", opt,
             static_cast<double>(*value));
  if (given) *given = set == PETSC_TRUE;
  record(opt, number(*value));
  PetscFunctionReturn(PETSC_SUCCESS);
}
/// A vector option of a dim-dimensional run: dim components, or three with the ones beyond dim zero.
PetscErrorCode finite_real_array(PetscOptionItems *PetscOptionsObject, MPI_Comm comm, const char *opt,
                                 const char *help, int dim, PetscReal *value) {
  PetscFunctionBeginUser;
  PetscBool set = PETSC_FALSE;
  int given = 0;
  PetscCall(check_value(PetscOptionsObject, opt, ValueKind::Real, &given));
  PetscCheck(given == 0 || given == dim || given == 3, comm, PETSC_ERR_USER,
             "%s: %d components given; a %d-D run takes %d (or 3 with the ones beyond %d zero)", opt, given,
             dim, dim, dim);
  PetscInt nmax = 3, *n = &nmax;
  PetscCall(PetscOptionsRealArray(opt, help, "", value, n, &set));
  for (int k = dim; set && k < *n; ++k)
    PetscCheck(value[k] == 0, comm, PETSC_ERR_USER, "%s: component %d is %g in a %d-D run (must be 0)", opt,
               k, static_cast<double>(value[k]), dim);
  for (PetscInt k = 0; set && k < *n; ++k)
    PetscCheck(std::isfinite(value[k]), comm, PETSC_ERR_USER, "%s: component %d is %g, not a finite number",
               opt, static_cast<int>(k), static_cast<double>(value[k]));
  record(opt, number(value[0]) + "," + number(value[1]) + "," + number(value[2]));
  PetscFunctionReturn(PETSC_SUCCESS);
}

namespace {

/// The scene, first: it provides the defaults of everything below (-scene, -scene_variant, the IC file).
PetscErrorCode read_scene(Config &c, MPI_Comm comm, std::unique_ptr<Scene> *scene_out, SceneDefaults *defaults) {
  PetscFunctionBeginUser;
  PetscBool flg;
  PetscCall(PetscOptionsHasHelp(nullptr, &flg));
  c.help = flg;

  // The scene first: it provides the defaults of everything below.
  const std::vector<std::string> scenes = scene_names();
  int scene_index = 0;
  for (size_t i = 0; i < scenes.size(); ++i)
    if (scenes[i] == c.scene) scene_index = static_cast<int>(i);
  std::unique_ptr<Scene> sc;
  PetscOptionsBegin(comm, "", "Scene", "sph");
  PetscCall(choice_option(PetscOptionsObject, comm, "-scene", "Scene", scenes, &scene_index));
  c.scene = scenes[scene_index];
  sc = make_scene(c.scene);
  const std::vector<std::string> variants = sc->variants();
  if (!variants.empty()) {
    int vi = 0;
    PetscCall(choice_option(PetscOptionsObject, comm, "-scene_variant", "Scene variant", variants, &vi));
    c.scene_variant = variants[vi];
  }
  if (c.scene == "file") {
    char buf[PETSC_MAX_PATH_LEN] = "";
    PetscCall(PetscOptionsString("-ic", "Initial-condition file (GADGET/SWIFT HDF5 layout)", "", buf, buf, sizeof buf,
                                 nullptr));
    int bi = 0;
    PetscCall(choice_option(PetscOptionsObject, comm, "-ic_boundary", "Boundary of every axis of the IC box",
                            {"periodic", "mirror", "open"}, &bi));
    // The box overrides (the scene reads them): one value for every axis, or one per axis.
    for (const char *opt : {"-ic_box_size", "-ic_box_origin"}) {
      const bool size = !std::strcmp(opt, "-ic_box_size");
      int given = 0;
      PetscCall(check_value(PetscOptionsObject, opt, ValueKind::Real, &given));
      PetscCheck(given <= 3, comm, PETSC_ERR_USER, "%s: %d components given (1, or one per axis)", opt,
                 given);
      PetscReal v[3] = {1, 1, 1};
      PetscInt n = 3;
      PetscBool set = PETSC_FALSE;
      PetscCall(PetscOptionsRealArray(opt,
                                      size ? "Box size L or Lx,Ly,Lz (default: Header/BoxSize)"
                                           : "Box origin x,y,z (default: Header/BoxOrigin or 0)",
                                      "", v, &n, &set));
      for (PetscInt k = 0; set && k < n; ++k)
        PetscCheck(std::isfinite(v[k]) && (!size || v[k] > 0), comm, PETSC_ERR_USER,
                   "%s: component %d is %g, %s", opt, static_cast<int>(k), static_cast<double>(v[k]),
                   size ? "not a positive finite number" : "not a finite number");
    }
  }
  PetscOptionsEnd();
  record("-scene_variant", c.scene_variant); // also when the scene has no variants (then empty)

  const SceneDefaults sd = sc->defaults(c.scene_variant);
  *defaults = sd;
  c.dim = sd.dim;
  c.resolution = sd.resolution;
  c.gamma = sd.gamma;
  c.t_end = sd.t_end;
  c.output_interval = sd.output_interval;
  c.diagnostics_interval = sd.diagnostics_interval;
  c.av_type = sd.av_type;
  c.av_alpha = sd.av_alpha;
  c.av_switch = sd.av_switch;
  c.h_tolerance = sd.h_tolerance;
  c.formulation = sd.formulation;
  c.ac_type = sd.ac_type;
  c.kernel = sd.kernel;
  c.eta = sd.eta;
  c.gravity = sd.gravity;
  for (int a = 0; a < 3; ++a) c.gravity_g[a] = sd.gravity_g[a], c.gravity_centre[a] = sd.gravity_centre[a];
  c.gravity_mass = sd.gravity_mass, c.gravity_softening = sd.gravity_softening;
  for (int k = 0; k < 3; ++k) c.units_cgs[k] = sd.units_cgs[k];
  c.isothermal = sd.isothermal;
  c.h_max = sd.h_max;
  c.cfl = sd.cfl;

  *scene_out = std::move(sc);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Dimension, resolution, equation of state, gravity, the velocity separation, the scene knobs.
PetscErrorCode read_geometry(Config &c, MPI_Comm comm, const SceneDefaults &sd) {
  PetscFunctionBeginUser;
  PetscOptionsBegin(comm, "", "Scene geometry and equation of state", "sph");
  PetscCall(int_option(PetscOptionsObject, "-dim", "Dimension (1, 2 or 3)", "", &c.dim));
  PetscCheck(c.dim >= 1 && c.dim <= 3, comm, PETSC_ERR_USER, "-dim %d: the dimension must be 1, 2 or 3", c.dim);
  if (sd.gravity_down > 0) { // the scene's gravity points down the last axis of the chosen dimension
    for (int a = 0; a < 3; ++a) c.gravity_g[a] = 0.0;
    c.gravity_g[c.dim - 1] = -sd.gravity_down;
  }
  PetscCall(int_option(PetscOptionsObject, "-scene_resolution",
                       "Particles per unit length of the scene's reference region", "", &c.resolution));
  PetscCall(finite_real(PetscOptionsObject, comm, "-eos_gamma", "Adiabatic index of the ideal gas", "", c.gamma,
                        &c.gamma));
  PetscCall(finite_real(PetscOptionsObject, comm, "-eos_ambient_pressure",
                        "Ambient pressure P_b: the momentum equation uses P - P_b (0: off)", "",
                        c.ambient_pressure, &c.ambient_pressure));
  {
    PetscCall(choice_flag(PetscOptionsObject, comm, "-eos_type",
                          "Equation of state: ideal gas, or isothermal (u fixed, c^2 = (gamma-1) u)",
                          {"ideal", "isothermal"}, &c.isothermal));
    int gi = static_cast<int>(c.gravity);
    PetscCall(choice_option(PetscOptionsObject, comm, "-gravity", "External gravity", gravity_names(), &gi));
    c.gravity = static_cast<Gravity>(gi);
    PetscCall(choice_flag(PetscOptionsObject, comm, "-velocity_separation",
                          "Imaeda-Inutsuka velocity separation (fluid velocity = smoothed particle velocity)",
                          {"none", "ii"}, &c.ii));
    { // read (and checked) with the scheme off too, so that a misspelt -ii_ option is an error either way
      PetscCall(
          int_option(PetscOptionsObject, "-ii_level",
                     "0: positions frozen at the predictor (linear solve); 1: positions x + dt V implicit "
                     "(Newton-Krylov, kdk)",
                     "", &c.ii_level));
      PetscCheck(c.ii_level == 0 || c.ii_level == 1, comm, PETSC_ERR_USER, "-ii_level %d: must be 0 or 1", c.ii_level);
      PetscCall(choice_flag(PetscOptionsObject, comm, "-ii_form",
                            "filter: V from S V = u; mass_matrix: dV/dt from S A = a", {"filter", "mass_matrix"},
                            &c.ii_mass_matrix));
      PetscCall(finite_real(PetscOptionsObject, comm, "-ii_lambda",
                            "Tikhonov weight lambda of the least-squares solve", "", c.ii_lambda, &c.ii_lambda));
      PetscCheck(c.ii_lambda > 0 && std::isfinite(c.ii_lambda), comm, PETSC_ERR_USER, "-ii_lambda %g: must be > 0",
                 c.ii_lambda);
      PetscCall(choice_flag(PetscOptionsObject, comm, "-ii_lambda_mode",
                            "constant: lambda everywhere; compression: raised towards -ii_lambda_compression "
                            "where the flow compresses or expands rather than shears (V -> u at shocks)",
                            {"constant", "compression"}, &c.ii_lambda_local));
      PetscCall(finite_real(PetscOptionsObject, comm, "-ii_lambda_compression",
                            "lambda where the flow is pure compression (-ii_lambda_mode compression)", "",
                            c.ii_lambda_compression, &c.ii_lambda_compression));
      PetscCheck(c.ii_lambda_compression >= c.ii_lambda, comm, PETSC_ERR_USER,
                 "-ii_lambda_compression %g: must be >= -ii_lambda %g", c.ii_lambda_compression, c.ii_lambda);
      PetscCall(choice_flag(PetscOptionsObject, comm, "-ii_operator", "Normal-equation operator",
                            {"shell", "assembled"}, &c.ii_assembled));
      const std::vector<std::string> pcs = {"petsc", "neumann", "chebyshev"};
      int pc = static_cast<int>(std::find(pcs.begin(), pcs.end(), c.ii_preconditioner) - pcs.begin());
      PetscCall(choice_option(PetscOptionsObject, comm, "-ii_preconditioner",
                              "petsc (-ii_pc_type), or our Jacobi-scaled Neumann / Chebyshev polynomial", pcs, &pc));
      c.ii_preconditioner = pcs[pc];
      PetscCall(int_option(PetscOptionsObject, "-ii_poly_degree", "Degree of the polynomial preconditioner",
                           "", &c.ii_poly_degree));
      PetscCheck(c.ii_poly_degree >= 1 && c.ii_poly_degree <= 50, comm, PETSC_ERR_USER,
                 "-ii_poly_degree %d: must lie in 1..50", c.ii_poly_degree);
      const std::vector<std::string> guesses = {"u", "previous", "zero", "perturbed"};
      int g = static_cast<int>(std::find(guesses.begin(), guesses.end(), c.ii_initial_guess) - guesses.begin());
      PetscCall(choice_option(PetscOptionsObject, comm, "-ii_initial_guess", "Initial guess of the solve", guesses, &g));
      c.ii_initial_guess = guesses[g];
      PetscCall(choice_flag(PetscOptionsObject, comm, "-ii_thermal",
                            "Compression work in the energy equation from the fluid velocity u (energy "
                            "conserving) or the particle velocity V (the SPH density's own rate)",
                            {"fluid", "particle"}, &c.ii_thermal_particle));
      PetscCall(choice_flag(PetscOptionsObject, comm, "-ii_on_divergence",
                            "A solve that does not converge stops the run with a diagnostic snapshot, or is "
                            "counted (summary.json) and the run goes on",
                            {"stop", "continue"}, &c.ii_continue_on_divergence));
    }
    PetscCall(read_module_options(gravity_registry(), PetscOptionsObject, comm, c)); // the fields' own
  }
  {
    PetscCall(finite_real_array(PetscOptionsObject, comm, "-scene_velocity",
                                "Bulk velocity vx,vy,vz added to every free particle of a scene that takes one (a "
                                "Galilean test, diagnostics in the moving frame; docs/scenes.md)",
                                c.dim, c.scene_velocity));
    PetscCall(finite_real(PetscOptionsObject, comm, "-scene_amplitude",
                          "Scene amplitude (shear: velocity amplitude A; <0: default)", "", c.scene_amplitude,
                          &c.scene_amplitude));
    PetscCall(finite_real(PetscOptionsObject, comm, "-scene_width",
                          "Scene width (ring: Gaussian width w; annulus: edge taper; <0: default)", "",
                          c.scene_width, &c.scene_width));
    PetscCall(finite_real(PetscOptionsObject, comm, "-scene_jitter",
                          "Displace every free particle of the initial condition by up to this times 1/resolution "
                          "per axis (uniform, from -scene_seed and the particle ID; 0: off): one realisation of an "
                          "ensemble",
                          "", c.scene_jitter, &c.scene_jitter));
    PetscCall(int_option(PetscOptionsObject, "-scene_seed", "Seed of -scene_jitter and -scene_arrangement random", "",
                         &c.scene_seed));
    const std::vector<std::string> arrangements = {"lattice", "glass", "random"};
    int ai = static_cast<int>(std::find(arrangements.begin(), arrangements.end(), c.scene_arrangement) -
                              arrangements.begin());
    PetscCall(choice_option(PetscOptionsObject, comm, "-scene_arrangement",
                            "Where the scene's lattice sites put their particles: the lattice, a relaxed glass tile "
                            "(-scene_glass) tiled over it site by site, or one random point per cell",
                            arrangements, &ai));
    c.scene_arrangement = arrangements[ai];
    char buf[PETSC_MAX_PATH_LEN] = "";
    PetscBool set = PETSC_FALSE;
    PetscCall(PetscStrncpy(buf, c.scene_glass.c_str(), sizeof buf));
    PetscCall(PetscOptionsString("-scene_glass", "Glass tile of -scene_arrangement glass (HDF5; scripts/make_glass)",
                                 "", buf, buf, sizeof buf, &set));
    c.scene_glass = buf;
    if (set) record("-scene_glass", c.scene_glass);
  }
  PetscOptionsEnd();
  PetscCheck(c.scene_jitter >= 0 && c.scene_jitter <= 0.25, comm, PETSC_ERR_USER,
             "-scene_jitter %g: must lie in [0, 0.25] (units of the spacing 1/resolution)", c.scene_jitter);
  PetscCheck(c.scene_seed >= 0, comm, PETSC_ERR_USER, "-scene_seed %d: must be >= 0", c.scene_seed);
  PetscCheck(c.resolution > 0, comm, PETSC_ERR_USER, "-scene_resolution %d: must be a positive integer",
             c.resolution);
  PetscCheck(c.gamma > 1.0, comm, PETSC_ERR_USER, "-eos_gamma %g: must be > 1", c.gamma);
  PetscCheck(std::isfinite(c.ambient_pressure) && c.ambient_pressure >= 0.0, comm, PETSC_ERR_USER,
             "-eos_ambient_pressure %g: must be >= 0", c.ambient_pressure);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// The SPH formulation, kernel, smoothing lengths and gradients.
PetscErrorCode read_formulation(Config &c, MPI_Comm comm) {
  PetscFunctionBeginUser;
  PetscOptionsBegin(comm, "", "SPH formulation and kernel", "sph");
  {
    int fi = static_cast<int>(c.formulation);
    const std::string help = registry_help("Formulation", formulation_registry());
    PetscCall(choice_option(PetscOptionsObject, comm, "-sph_formulation", help.c_str(), formulation_names(), &fi));
    c.formulation = static_cast<Formulation>(fi);
    int nk;
    const KernelInfo *tab = kernel_table(&nk);
    std::vector<std::string> kn;
    for (int i = 0; i < nk; ++i) kn.emplace_back(tab[i].name);
    int ki = static_cast<int>(c.kernel);
    PetscCall(choice_option(PetscOptionsObject, comm, "-sph_kernel", "Kernel", kn, &ki));
    c.kernel = static_cast<KernelType>(ki);
    int gi = static_cast<int>(c.gradient);
    PetscCall(choice_option(PetscOptionsObject, comm, "-sph_gradient", "Kernel gradient of the pressure force",
                            {"kernel", "corrected", "corrected_central"}, &gi));
    c.gradient = static_cast<GradientType>(gi);
    int ri = static_cast<int>(c.regularise);
    PetscCall(choice_option(PetscOptionsObject, comm, "-sph_regularise",
                            "Particle regularisation (sph/regularise.hpp): none, or zero_mean, a central pair force "
                            "repulsive inside the mean spacing and attractive beyond, with no net pressure; shift, "
                            "particles moved down the concentration gradient after each step, their fields "
                            "corrected to first order (Lind et al. 2012)",
                            {"none", "zero_mean", "shift"}, &ri));
    c.regularise = static_cast<Regularise>(ri);
    PetscCall(finite_real(PetscOptionsObject, comm, "-sph_regularise_strength",
                          "Strength kappa of the regulariser, in units of the pressure force's scale", "",
                          c.regularise_strength, &c.regularise_strength));
    PetscCheck(c.regularise_strength >= 0, comm, PETSC_ERR_USER, "-sph_regularise_strength %g: must be >= 0",
               c.regularise_strength);
    PetscCall(finite_real(PetscOptionsObject, comm, "-sph_regularise_range",
                          "Where the regulariser turns from repulsive to attractive, in local mean spacings", "",
                          c.regularise_range, &c.regularise_range));
    PetscCheck(c.regularise_range > 0, comm, PETSC_ERR_USER, "-sph_regularise_range %g: must be > 0",
               c.regularise_range);
    PetscCall(finite_real(PetscOptionsObject, comm, "-sph_regularise_speed",
                          "The regulariser's scale as a sound speed V (V^2 / rho instead of P / rho^2; 0: the pressure's)",
                          "", c.regularise_speed, &c.regularise_speed));
    PetscCheck(c.regularise_speed >= 0, comm, PETSC_ERR_USER, "-sph_regularise_speed %g: must be >= 0",
               c.regularise_speed);
    int pi = static_cast<int>(c.h_predict);
    PetscCall(choice_option(PetscOptionsObject, comm, "-sph_h_predict",
                            "Support-radius prediction before the density pass (number_density: dH/dt = +H div v / d, "
                            "as rho ~ H^-d gives; reversed: the opposite sign, the earlier default, for comparison; none: last H)",
                            kHPredictNames, &pi));
    c.h_predict = static_cast<HPredict>(pi);
    int si = static_cast<int>(c.simd);
    PetscCall(
        choice_option(PetscOptionsObject, comm, "-sph_simd",
                      "Pair-selection kernels (auto: the best this CPU runs; every choice gives the same "
                      "results)",
                      simd::path_names(), &si));
    c.simd = static_cast<simd::Path>(si);
  }
  PetscCheck(simd::runs_here(c.simd), comm, PETSC_ERR_USER,
             "-sph_simd %s: this CPU does not run it (it runs: %s)", simd::path_name(c.simd),
             simd::paths_here().c_str());
  PetscCall(finite_real(PetscOptionsObject, comm, "-sph_eta",
                        "Resolution eta = h/dx (Dehnen-Aly h = H/gamma_K)", "", c.eta, &c.eta));
  PetscCall(finite_real(PetscOptionsObject, comm, "-sph_h_tolerance",
                        "Relative tolerance of the smoothing-length Newton iteration", "", c.h_tolerance,
                        &c.h_tolerance));
  PetscCall(finite_real(PetscOptionsObject, comm, "-sph_h_max",
                        "Upper bound of the support radius H (0: bounded by the halo only)", "", c.h_max,
                        &c.h_max));
  PetscCall(finite_real(PetscOptionsObject, comm, "-sph_cell_factor",
                        "Cell-list edge relative to the typical support radius", "", c.cell_factor,
                        &c.cell_factor));
  PetscCall(
      finite_real(PetscOptionsObject, comm, "-sph_gradient_isotropy",
                  "Corrected gradient: full correction where lambda_min(M)/mean(lambda) >= this, none below "
                  "half of it",
                  "", c.gradient_isotropy, &c.gradient_isotropy));
  PetscOptionsEnd();
  PetscCheck(std::isfinite(c.eta) && c.eta > 0, comm, PETSC_ERR_USER, "-sph_eta %g: must be positive", c.eta);
  if (c.regularise == Regularise::ZeroMean) {
    const double Q = zero_mean_range(c.dim, c.regularise_range), support = kernel_info(c.kernel).gamma_K[c.dim - 1] * c.eta;
    PetscCheck(Q <= support, comm, PETSC_ERR_USER,
               "-sph_regularise_range %g: the force reaches %.3g mean spacings, beyond the kernel's support (%.3g "
               "at -sph_eta %g): lower the range or raise -sph_eta",
               c.regularise_range, Q, support, c.eta);
  }
  PetscCheck(c.h_tolerance > 0 && c.h_tolerance < 0.1, comm, PETSC_ERR_USER,
             "-sph_h_tolerance %g: must lie in (0, 0.1)", c.h_tolerance);
  PetscCheck(c.h_max >= 0, comm, PETSC_ERR_USER, "-sph_h_max %g: must be >= 0", c.h_max);
  PetscCheck(std::isfinite(c.gradient_isotropy) && c.gradient_isotropy > 0.0 && c.gradient_isotropy <= 1.0, comm,
             PETSC_ERR_USER, "-sph_gradient_isotropy %g: must lie in (0, 1]", c.gradient_isotropy);
  PetscCheck(c.gradient == GradientType::Kernel || c.ambient_pressure == 0.0, comm, PETSC_ERR_USER,
             "-sph_gradient %s with -eos_ambient_pressure: not supported (the ambient term's energy budget uses "
             "the kernel gradient)",
             gradient_name(c.gradient));
  PetscCheck(c.cell_factor >= 0.25 && c.cell_factor <= 4, comm, PETSC_ERR_USER,
             "-sph_cell_factor %g: must lie in [0.25, 4]", c.cell_factor);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Artificial viscosity, its switches, and conduction.
PetscErrorCode read_viscosity(Config &c, MPI_Comm comm) {
  PetscFunctionBeginUser;
  PetscOptionsBegin(comm, "", "Artificial viscosity", "sph");
  PetscCall(finite_real(PetscOptionsObject, comm, "-av_alpha", "Viscosity coefficient alpha", "", c.av_alpha,
                        &c.av_alpha));
  {
    int ai = static_cast<int>(c.av_type);
    const std::string form_help = registry_help("Artificial viscosity form", viscosity_registry());
    PetscCall(choice_option(PetscOptionsObject, comm, "-av_type", form_help.c_str(), viscosity_names(), &ai));
    c.av_type = static_cast<AVType>(ai);
    c.av_beta = viscosity_module(c.av_type).beta(c.av_alpha);
    int si = static_cast<int>(c.av_switch);
    const std::string help = registry_help("Viscosity switch", switch_registry());
    PetscCall(choice_option(PetscOptionsObject, comm, "-av_switch", help.c_str(), switch_names(), &si));
    c.av_switch = static_cast<AVSwitch>(si);
    // The switch's own defaults (alpha bounds, decay, initial alpha) before those options are read.
    if (const auto set = switch_module(c.av_switch).defaults) set(c);
  }
  PetscCall(finite_real(PetscOptionsObject, comm, "-av_alpha_min",
                        "Lower bound of alpha for time-dependent switches", "", c.av_alpha_min, &c.av_alpha_min));
  PetscCall(finite_real(PetscOptionsObject, comm, "-av_alpha_max",
                        "Upper bound of alpha for time-dependent switches", "", c.av_alpha_max, &c.av_alpha_max));
  PetscCall(finite_real(PetscOptionsObject, comm, "-av_decay",
                        "Decay constant: l of Cullen-Dehnen/SPHENIX/compression, sigma of "
                        "Morris-Monaghan",
                        "", c.av_decay, &c.av_decay));
  PetscCall(finite_real(PetscOptionsObject, comm, "-av_alpha_initial",
                        "Initial alpha of time-dependent switches", "", c.av_alpha_initial, &c.av_alpha_initial));
  PetscCall(read_module_options(switch_registry(), PetscOptionsObject, comm, c)); // the switches' own
  {
    static const std::vector<std::string> kReconstructNames = {"none", "linear", "linear_approaching"};
    int ri = !c.av_reconstruct ? 0 : c.av_reconstruct_receding ? 1 : 2;
    PetscCall(
        choice_option(PetscOptionsObject, comm, "-av_reconstruct",
                      "Pair viscosity on velocities reconstructed to the pair midpoint (slope-limited): "
                      "every pair they close (linear) or only approaching pairs (linear_approaching)",
                      kReconstructNames, &ri));
    c.av_reconstruct = ri > 0, c.av_reconstruct_receding = ri == 1;
  }
  PetscCall(
      finite_real(PetscOptionsObject, comm, "-av_reconstruct_cap",
                  "linear_approaching: reconstructed approach speed at most this times the actual one (>= 1)",
                  "", c.av_reconstruct_cap, &c.av_reconstruct_cap));
  {
    int ci = static_cast<int>(c.ac_type);
    const std::string help = registry_help("Artificial conduction", conduction_registry());
    PetscCall(choice_option(PetscOptionsObject, comm, "-ac_type", help.c_str(), conduction_names(), &ci));
    c.ac_type = static_cast<ACType>(ci);
    if (const auto set = conduction_module(c.ac_type).defaults) set(c);
  }
  PetscCall(finite_real(PetscOptionsObject, comm, "-ac_alpha",
                        "Conduction alpha_u (price08) or initial alpha_D (sphenix)", "", c.ac_alpha,
                        &c.ac_alpha));
  PetscCall(read_module_options(conduction_registry(), PetscOptionsObject, comm, c)); // the schemes' own
  PetscCall(finite_real(
      PetscOptionsObject, comm, "-av_beta",
      "beta: signal-velocity factor (monaghan97, default 3), quadratic term (mg, 2 alpha; vnr, 2)", "",
      c.av_beta, &c.av_beta));
  PetscOptionsEnd();
  PetscCheck(c.av_alpha >= 0 && std::isfinite(c.av_alpha), comm, PETSC_ERR_USER, "-av_alpha %g: must be >= 0",
             c.av_alpha);
  PetscCheck(c.av_beta >= 0 && std::isfinite(c.av_beta), comm, PETSC_ERR_USER, "-av_beta %g: must be >= 0", c.av_beta);
  PetscCheck(c.av_alpha_min >= 0 && c.av_alpha_max >= c.av_alpha_min, comm, PETSC_ERR_USER,
             "-av_alpha_min %g / -av_alpha_max %g: need 0 <= min <= max", c.av_alpha_min, c.av_alpha_max);
  PetscCheck(c.av_decay > 0, comm, PETSC_ERR_USER, "-av_decay %g: must be positive", c.av_decay);
  PetscCheck(c.av_alpha_initial >= 0 && c.av_alpha_initial <= c.av_alpha_max, comm, PETSC_ERR_USER,
             "-av_alpha_initial %g: must lie in [0, -av_alpha_max %g]", c.av_alpha_initial, c.av_alpha_max);
  PetscCheck(!c.av_directional || (c.av_switch == AVSwitch::Compression && c.av_type == AVType::Monaghan97), comm,
             PETSC_ERR_USER, "-av_directional needs -av_switch compression with -av_type monaghan97");
  PetscCheck(!c.av_reconstruct ||
                 (viscosity_module(c.av_type).pairwise && !c.av_directional),
             comm, PETSC_ERR_USER,
             "-av_reconstruct needs a pair viscosity: -av_type monaghan97 or mg, without -av_directional");
  PetscCheck(c.av_reconstruct_cap >= 1.0, comm, PETSC_ERR_USER, "-av_reconstruct_cap %g: must be >= 1",
             c.av_reconstruct_cap);
  PetscCheck(c.ac_alpha >= 0 && c.ac_beta >= 0 && c.ac_alpha_max >= 0, comm, PETSC_ERR_USER,
             "-ac_alpha/-ac_beta/-ac_alpha_max: must be >= 0");
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// The time integrator: PETSc TS or SUNDIALS, their tolerances and step bounds.
PetscErrorCode read_integrator(Config &c, MPI_Comm comm) {
  PetscFunctionBeginUser;
  PetscOptionsBegin(comm, "", "Time integrator", "sph");
  {
    int ii = static_cast<int>(c.integrator);
    PetscCall(choice_option(PetscOptionsObject, comm, "-integrator",
                            "Time integrator: PETSc TS (-ts_type kdk, rk, ssp, ...), SUNDIALS ARKODE or CVODE",
                            {"ts", "arkode", "cvode"}, &ii));
    c.integrator = static_cast<IntegratorKind>(ii);
    const std::vector<std::string> am = {"erk", "dirk", "imex"};
    int mi = 0;
    for (size_t k = 0; k < am.size(); ++k)
      if (am[k] == c.arkode_method) mi = static_cast<int>(k);
    PetscCall(choice_option(PetscOptionsObject, comm, "-arkode_method",
                            "ARKODE: explicit ERKStep, implicit (DIRK) or IMEX ARKStep with a PETSc SNES", am, &mi));
    c.arkode_method = am[mi];
    auto table = [&](const char *opt, const char *help, const std::vector<std::string> &names,
                     std::string *value) -> PetscErrorCode {
      PetscFunctionBeginUser;
      char buf[128] = "";
      PetscBool set;
      PetscCall(PetscStrncpy(buf, value->c_str(), sizeof buf));
      PetscCall(PetscOptionsString(opt, help, "", buf, buf, sizeof buf, &set));
      if (set) {
        std::string v = buf;
        for (char &ch : v) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
        if (v.rfind("ARKODE_", 0) != 0) v = "ARKODE_" + v;
        int k;
        std::vector<std::string> upper = names;
        for (auto &nm : upper)
          for (char &ch : nm) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
        PetscCall(choose(comm, opt, v, upper, &k));
        *value = names[k];
      }
      record(opt, *value);
      PetscFunctionReturn(PETSC_SUCCESS);
    };
    PetscCall(table("-arkode_erk_table", "ARKODE explicit Butcher table (e.g. dormand_prince_7_4_5)",
                    erk_table_names(), &c.arkode_erk_table));
    PetscCall(table("-arkode_dirk_table", "ARKODE implicit Butcher table (e.g. sdirk_5_3_4)", dirk_table_names(),
                    &c.arkode_dirk_table));
    PetscCall(finite_real(PetscOptionsObject, comm, "-arkode_rtol", "ARKODE relative tolerance", "",
                          c.arkode_rtol, &c.arkode_rtol));
    PetscCall(finite_real(PetscOptionsObject, comm, "-arkode_atol", "ARKODE absolute tolerance", "",
                          c.arkode_atol, &c.arkode_atol));
    PetscCall(bool_option(PetscOptionsObject, "-arkode_fixed_step",
                          "ARKODE: fixed steps set by the CFL/energy/force bounds", &c.arkode_fixed_step));
    int ci = c.cvode_method == "adams" ? 1 : 0;
    PetscCall(choice_option(PetscOptionsObject, comm, "-cvode_method", "CVODE linear multistep family",
                            {"bdf", "adams"}, &ci));
    c.cvode_method = ci ? "adams" : "bdf";
    PetscCall(finite_real(PetscOptionsObject, comm, "-cvode_rtol", "CVODE relative tolerance", "", c.cvode_rtol,
                          &c.cvode_rtol));
    PetscCall(finite_real(PetscOptionsObject, comm, "-cvode_atol", "CVODE absolute tolerance", "", c.cvode_atol,
                          &c.cvode_atol));
    PetscCall(int_option(PetscOptionsObject, "-cvode_max_order",
                         "CVODE maximum order (0: 5 for BDF, 12 for Adams)", "", &c.cvode_max_order));
    PetscCall(finite_real(PetscOptionsObject, comm, "-ts_dt_min",
                          "Stop with a diagnostic snapshot if the step falls below this", "", c.ts_dt_min,
                          &c.ts_dt_min));
    PetscCall(finite_real(PetscOptionsObject, comm, "-ts_fixed_dt",
                          "Fixed step (all integrators) instead of the CFL/energy/force bounds", "",
                          c.ts_fixed_dt, &c.ts_fixed_dt));
    PetscCall(int_option(PetscOptionsObject, "-ts_block_limiter",
                         "-ts_type kdk_block: a particle's step is at most 2^L times its neighbours' (Saitoh & "
                         "Makino 2009), and a neighbour woken by a shorter one is moved to a shorter step at once; "
                         "-1: no limiter",
                         "", &c.block_limiter));
    PetscCall(int_option(PetscOptionsObject, "-ts_block_levels",
                         "-ts_type kdk_block: the most halvings of a cycle (steps down to cycle / 2^levels)", "",
                         &c.block_levels));
    PetscCall(finite_real(PetscOptionsObject, comm, "-ts_block_dt_max",
                          "-ts_type kdk_block: the longest step, the length of a cycle (0: each cycle runs to the "
                          "next output or end time; time series rows between are predicted)",
                          "", c.block_dt_max, &c.block_dt_max));
  }
  PetscOptionsEnd();
  {
    char tt[64] = "";
    PetscBool given = PETSC_FALSE;
    PetscCall(PetscOptionsGetString(nullptr, nullptr, "-ts_type", tt, sizeof tt, &given));
    c.block_steps = c.integrator == IntegratorKind::TS && given && std::strcmp(tt, "kdk_block") == 0;
  }
  PetscCheck(c.block_limiter >= -1 && c.block_limiter <= 20, comm, PETSC_ERR_USER,
             "-ts_block_limiter %d: must lie in [-1, 20] (-1: off)", static_cast<int>(c.block_limiter));
  PetscCheck(c.block_levels >= 1 && c.block_levels <= 50, comm, PETSC_ERR_USER,
             "-ts_block_levels %d: must lie in [1, 50]", static_cast<int>(c.block_levels));
  PetscCheck(c.block_dt_max >= 0, comm, PETSC_ERR_USER, "-ts_block_dt_max: must be >= 0");
  PetscCheck(c.arkode_rtol > 0 && c.arkode_atol > 0, comm, PETSC_ERR_USER, "-arkode_rtol/-arkode_atol: must be > 0");
  PetscCheck(c.cvode_rtol > 0 && c.cvode_atol > 0, comm, PETSC_ERR_USER, "-cvode_rtol/-cvode_atol: must be > 0");
  PetscCheck(c.cvode_max_order >= 0 && c.cvode_max_order <= (c.cvode_method == "bdf" ? 5 : 12), comm, PETSC_ERR_USER,
             "-cvode_max_order %d: must lie in [0, %d] for %s", c.cvode_max_order, c.cvode_method == "bdf" ? 5 : 12,
             c.cvode_method.c_str());
  PetscCheck(c.ts_dt_min >= 0 && c.ts_fixed_dt >= 0, comm, PETSC_ERR_USER, "-ts_dt_min/-ts_fixed_dt: must be >= 0");
  PetscCheck(!(c.integrator == IntegratorKind::Arkode && c.arkode_method == "imex" && c.gravity == Gravity::None), comm,
             PETSC_ERR_USER,
             "-arkode_method imex: the implicit part is the external gravity; use it with -gravity uniform|point");
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Glass relaxation (scripts/make_glass): damped motion or FIRE, u held fixed.
PetscErrorCode read_relaxation(Config &c, MPI_Comm comm) {
  PetscFunctionBeginUser;
  PetscOptionsBegin(comm, "", "Relaxation (glass making)", "sph");
  PetscCall(finite_real(PetscOptionsObject, comm, "-relax_damping",
                        "Relaxation (glass making, scripts/make_glass): add -v / TAU to every acceleration and hold "
                        "u fixed (0: off)", "", c.relax_damping, &c.relax_damping));
  PetscCheck(c.relax_damping >= 0, comm, PETSC_ERR_USER, "-relax_damping %g: must be >= 0 (a time; 0: off)",
             c.relax_damping);
  PetscCall(bool_option(PetscOptionsObject, "-relax_fire",
                        "Relaxation by FIRE (Bitzek et al. 2006; glass making): the velocities turned towards the "
                        "force, the step grown while the power is positive, the motion stopped when it is not; "
                        "u fixed", &c.relax_fire));
  PetscCall(finite_real(PetscOptionsObject, comm, "-relax_fire_max_step",
                        "FIRE's largest step as a multiple of the explicit bound", "", c.relax_fire_max_step,
                        &c.relax_fire_max_step));
  PetscCall(finite_real(PetscOptionsObject, comm, "-relax_fire_tolerance",
                        "End the FIRE relaxation when the rms acceleration falls below this (0: run to the end time)",
                        "", c.relax_fire_tolerance, &c.relax_fire_tolerance));
  PetscCheck(c.relax_fire_max_step >= 1, comm, PETSC_ERR_USER, "-relax_fire_max_step %g: must be >= 1",
             c.relax_fire_max_step);
  PetscCheck(c.relax_fire_tolerance >= 0, comm, PETSC_ERR_USER, "-relax_fire_tolerance %g: must be >= 0 (0: off)",
             c.relax_fire_tolerance);
  PetscCheck(!(c.relax_fire && c.relax_damping > 0), comm, PETSC_ERR_USER,
             "-relax_fire and -relax_damping: choose one relaxation");
  PetscOptionsEnd();
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// The scene parameters (-scene_contrast, -scene_pressure, -scene_energy, -scene_left, -scene_right):
/// what each means is the scene's (Scene::parameters() lists the ones it reads; Config::check refuses
/// the others), so they are read here once and their being set is recorded.
PetscErrorCode read_scene_parameters(Config &c, MPI_Comm comm) {
  PetscFunctionBeginUser;
  PetscOptionsBegin(comm, "", "Scene parameters", "sph");
  struct Scalar {
    const char *opt, *help;
    double *value;
  };
  const Scalar scalars[] = {
      {"-scene_contrast", "Density ratio of the scene's dense region to the rest (contact, square; <0: the scene's 4)",
       &c.scene_contrast},
      {"-scene_pressure", "Scene pressure (uniform 1, contact 2.5; sedov, noh: the background 1e-6; <0: the scene's)",
       &c.scene_pressure},
      {"-scene_energy", "Energy injected by the sedov blast (<0: 1)", &c.scene_energy}};
  for (const Scalar &s : scalars) {
    bool set = false;
    PetscCall(finite_real(PetscOptionsObject, comm, s.opt, s.help, "", *s.value, s.value, &set));
    if (!set) continue;
    PetscCheck(*s.value > 0, comm, PETSC_ERR_USER, "%s %g: must be > 0", s.opt, *s.value);
    c.scene_parameters_set.push_back(s.opt);
  }
  for (int side = 0; side < 2; ++side) {
    const char *opt = side ? "-scene_right" : "-scene_left";
    double *state = side ? c.scene_right : c.scene_left;
    PetscInt n = 3;
    PetscBool set = PETSC_FALSE;
    PetscCall(PetscOptionsRealArray(opt, side ? "Sod: rho,P,vx of the right state (default 0.125,0.1,0)"
                                              : "Sod: rho,P,vx of the left state (default 1,1,0)",
                                    "", state, &n, &set));
    if (!set) continue;
    PetscCheck(n == 3, comm, PETSC_ERR_USER, "%s: give rho,P,vx (3 numbers; %d given)", opt, static_cast<int>(n));
    for (int k = 0; k < 3; ++k)
      PetscCheck(std::isfinite(state[k]) && (k == 2 || state[k] > 0), comm, PETSC_ERR_USER,
                 "%s: %s is %g (must be %s)", opt, k == 0 ? "rho" : k == 1 ? "P" : "vx", state[k],
                 k == 2 ? "finite" : "a positive finite number");
    record(opt, number(state[0]) + "," + number(state[1]) + "," + number(state[2]));
    c.scene_parameters_set.push_back(opt);
  }
  PetscOptionsEnd();
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Test hooks: faults injected on purpose, to show that the run catches them (scripts/extremes).
PetscErrorCode read_test_hooks(Config &c, MPI_Comm comm) {
  PetscFunctionBeginUser;
  PetscOptionsBegin(comm, "", "Test hooks", "sph");
  PetscInt hook[2] = {-1, -1}, n = 2;
  PetscBool set = PETSC_FALSE;
  PetscCall(PetscOptionsIntArray("-test_inject_nan",
                                 "Test hook: set u of particle ID to NaN after step STEP (STEP,ID), to show the "
                                 "run stops there naming it",
                                 "", hook, &n, &set));
  if (set) {
    PetscCheck(n == 2 && hook[0] >= 1 && hook[1] >= 0, comm, PETSC_ERR_USER,
               "-test_inject_nan: give STEP,ID (STEP >= 1, ID >= 0)");
    c.test_nan_step = hook[0], c.test_nan_id = hook[1];
    record("-test_inject_nan", std::to_string(hook[0]) + "," + std::to_string(hook[1]));
  }
  PetscCall(bool_option(PetscOptionsObject, "-test_block_frame",
                        "Test hook (-ts_type kdk_block): every evaluation of an active subset is done twice, with the "
                        "frame of the particles that can pair with an active one and with every particle; the largest "
                        "difference of the active accelerations goes into summary.json",
                        &c.test_block_frame));
  PetscOptionsEnd();
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Time stepping, output, restarts, progress and the decomposition; the output schedules.
PetscErrorCode read_stepping(Config &c, MPI_Comm comm) {
  PetscFunctionBeginUser;
  PetscOptionsBegin(comm, "", "Time stepping and output", "sph");
  PetscCall(
      finite_real(PetscOptionsObject, comm, "-cfl", "Courant factor C in dt = 2 C H / v_sig", "", c.cfl, &c.cfl));
  PetscCall(finite_real(PetscOptionsObject, comm, "-cfl_energy",
                        "Energy criterion dt <= C_u u / |du/dt| (0: off)", "", c.cfl_energy, &c.cfl_energy));
  PetscCall(finite_real(PetscOptionsObject, comm, "-cfl_force",
                        "Force criterion dt <= C_a sqrt(h / |a|) (0: off)", "", c.cfl_force, &c.cfl_force));
  PetscCall(finite_real(PetscOptionsObject, comm, "-ts_max_time", "End time (scene default)", "TSSetMaxTime",
                        c.t_end, &c.t_end));
  PetscCall(int_option(PetscOptionsObject, "-ts_max_steps", "Maximum number of steps (-1: none)",
                       "TSSetMaxSteps", &c.max_steps));
  {
    char buf[PETSC_MAX_PATH_LEN];
    const std::string def = "output/" + c.scene + "_" + std::to_string(c.dim) + "d";
    PetscCall(PetscStrncpy(buf, def.c_str(), sizeof buf));
    PetscCall(PetscOptionsString("-output_dir", "Directory for snapshots and summary.json", "", buf, buf,
                                 sizeof buf, nullptr));
    c.output_dir = buf;
    record("-output_dir", c.output_dir);
    PetscCall(choice_flag(PetscOptionsObject, comm, "-output_precision", "Snapshot floating-point precision",
                          {"double", "single"}, &c.output_single));
    PetscCall(int_option(PetscOptionsObject, "-output_compression",
                         "gzip level of the snapshot datasets (0: none, 1-9)", "", &c.output_compression));
    PetscCall(read_unit_system(PetscOptionsObject, comm, c.units_cgs));
    const char *unit_opts[3] = {"-units_length_cgs", "-units_mass_cgs", "-units_time_cgs"};
    const char *unit_help[3] = {"Centimetres per code length unit, declared in the snapshots (default: the IC file's, else 1)",
                                "Grams per code mass unit, declared in the snapshots (default: the IC file's, else 1)",
                                "Seconds per code time unit, declared in the snapshots (default: the IC file's, else 1)"};
    for (int k = 0; k < 3; ++k) {
      PetscCall(finite_real(PetscOptionsObject, comm, unit_opts[k], unit_help[k], "", c.units_cgs[k], &c.units_cgs[k]));
      PetscCheck(c.units_cgs[k] > 0, comm, PETSC_ERR_USER, "%s %g: must be positive", unit_opts[k], c.units_cgs[k]);
    }
    PetscCall(finite_real(PetscOptionsObject, comm, "-checkpoint_interval",
                          "Wall-clock seconds between checkpoints (restartable snapshots; the last two kept)",
                          "", c.checkpoint_interval, &c.checkpoint_interval));
    PetscCall(finite_real(PetscOptionsObject, comm, "-wall_time_limit",
                          "Stop with a checkpoint before this many wall-clock seconds (0: none; SIGUSR1 and "
                          "SIGTERM stop the same way at the end of the step)",
                          "", c.wall_time_limit, &c.wall_time_limit));
    buf[0] = 0;
    PetscCall(PetscOptionsString("-restart", "Resume the run stored in this snapshot", "", buf, buf, sizeof buf,
                                 nullptr));
    c.restart = buf;
    record("-restart", c.restart);
  }
  PetscCall(finite_real(PetscOptionsObject, comm, "-output_interval",
                        "Simulation time between snapshots (0: first and last only)", "", c.output_interval,
                        &c.output_interval));
  PetscCall(finite_real(PetscOptionsObject, comm, "-diagnostics_interval",
                        "Simulation time between rows of timeseries.csv (0: first and last only)", "",
                        c.diagnostics_interval, &c.diagnostics_interval));
  PetscCall(finite_real(PetscOptionsObject, comm, "-progress_interval",
                        "Wall-clock seconds between progress lines (0: every step)", "", c.progress_interval,
                        &c.progress_interval));
  PetscCall(int_option(PetscOptionsObject, "-bench_rhs",
                       "Benchmark: evaluate the RHS this many times on the initial state", "", &c.bench_rhs));
  PetscCall(int_option(PetscOptionsObject, "-sort_interval",
                       "Steps between reorderings of the particles by cell (0: never)", "", &c.sort_interval));
  PetscCall(finite_real(PetscOptionsObject, comm, "-halo_skin",
                        "How far (relative to the support radius bound) a particle may leave its subdomain "
                        "before it migrates",
                        "", c.halo_skin, &c.halo_skin));
  PetscCall(int_option(PetscOptionsObject, "-balance_interval",
                       "Steps between load-balancing of the decomposition (0: never)", "",
                       &c.balance_interval));
  PetscCall(finite_real(PetscOptionsObject, comm, "-balance_threshold",
                        "Rebalance when max/mean particles per rank exceeds this", "", c.balance_threshold,
                        &c.balance_threshold));
  PetscCall(bool_option(PetscOptionsObject, "-check_counts", "Verify the global particle count after every migrate",
                        &c.check_counts));
  PetscCall(bool_option(
      PetscOptionsObject, "-check_memory",
      "Refuse, before allocating, a scene whose particle count cannot fit the memory of the ranks' "
      "nodes",
      &c.check_memory));
  PetscOptionsEnd();
  PetscCheck(c.cfl > 0 && c.cfl <= 1.0, comm, PETSC_ERR_USER, "-cfl %g: must lie in (0, 1]", c.cfl);
  PetscCheck(c.cfl_energy >= 0, comm, PETSC_ERR_USER, "-cfl_energy %g: must be >= 0 (0: off)", c.cfl_energy);
  PetscCheck(c.cfl_force >= 0, comm, PETSC_ERR_USER, "-cfl_force %g: must be >= 0 (0: off)", c.cfl_force);
  PetscCheck(c.diagnostics_interval >= 0, comm, PETSC_ERR_USER, "-diagnostics_interval %g: must be >= 0",
             c.diagnostics_interval);
  PetscCheck(c.progress_interval >= 0, comm, PETSC_ERR_USER, "-progress_interval %g: must be >= 0", c.progress_interval);
  PetscCheck(c.bench_rhs >= 0, comm, PETSC_ERR_USER, "-bench_rhs %d: must be >= 0 (0: off)", c.bench_rhs);
  PetscCheck(c.sort_interval >= 0, comm, PETSC_ERR_USER, "-sort_interval %d: must be >= 0 (0: never)", c.sort_interval);
  PetscCheck(c.balance_interval >= 0, comm, PETSC_ERR_USER, "-balance_interval %d: must be >= 0 (0: never)",
             c.balance_interval);
  PetscCheck(c.max_steps >= -1, comm, PETSC_ERR_USER, "-ts_max_steps %d: must be >= -1 (-1: no limit)", c.max_steps);
  PetscCheck(c.balance_threshold >= 1, comm, PETSC_ERR_USER,
             "-balance_threshold %g: must be >= 1 (the max/mean particles per rank)", c.balance_threshold);
  PetscCheck(c.t_end >= 0 && std::isfinite(c.t_end), comm, PETSC_ERR_USER, "-ts_max_time %g: must be >= 0", c.t_end);
  PetscCheck(c.halo_skin >= 0 && c.halo_skin <= 2, comm, PETSC_ERR_USER, "-halo_skin %g: must lie in [0, 2]", c.halo_skin);
  PetscCheck(c.output_interval >= 0, comm, PETSC_ERR_USER, "-output_interval %g: must be >= 0", c.output_interval);
  PetscCheck(!c.output_dir.empty(), comm, PETSC_ERR_USER, "-output_dir: must not be empty");
  PetscCheck(c.output_compression >= 0 && c.output_compression <= 9, comm, PETSC_ERR_USER,
             "-output_compression %d: must lie in 0..9", c.output_compression);
  PetscCheck(c.checkpoint_interval >= 0, comm, PETSC_ERR_USER, "-checkpoint_interval %g: must be >= 0",
             c.checkpoint_interval);
  PetscCheck(c.wall_time_limit >= 0, comm, PETSC_ERR_USER, "-wall_time_limit %g: must be >= 0 (0: none)",
             c.wall_time_limit);
  // The run lands on every output and diagnostics time. An interval below the run's time resolution
  // (times within 1e-12 max(1, t_end) count as reached) would hang the schedule's advance (eps / interval
  // additions per landing), and a tiny one would write a file or a row per step for ever: at most 10^6
  // snapshots and 10^7 rows, unless -ts_max_steps ends the run first.
  const struct {
    const char *name, *what;
    double interval, most;
  } schedules[] = {{"-output_interval", "snapshots", c.output_interval, 1e6},
                   {"-diagnostics_interval", "time-series rows", c.diagnostics_interval, 1e7}};
  for (const auto &s : schedules) {
    if (!(s.interval > 0)) continue;
    PetscCheck(s.interval >= 1e-11 * c.t_end, comm, PETSC_ERR_USER,
               "%s %g: below the time resolution of a run to -ts_max_time %g (at least %g)", s.name,
               s.interval, c.t_end, 1e-11 * c.t_end);
    const double n = c.t_end / s.interval;
    PetscCheck(n <= s.most || (c.max_steps >= 0 && c.max_steps <= s.most), comm, PETSC_ERR_USER,
               "%s %g: %.3g %s up to -ts_max_time %g (at most %.0e; raise the interval, or bound the run "
               "with -ts_max_steps)",
               s.name, s.interval, n, s.what, c.t_end, s.most);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace

/// Every option group in turn; the scene's own checks last.
PetscErrorCode Config::from_options(MPI_Comm comm) {
  PetscFunctionBeginUser;
  std::unique_ptr<Scene> sc;
  SceneDefaults sd;
  settings_.clear();
  g_read = &settings_;
  PetscCall(read_scene(*this, comm, &sc, &sd));
  PetscCall(read_geometry(*this, comm, sd)); // the scene's gravity direction
  PetscCall(read_formulation(*this, comm));
  PetscCall(read_viscosity(*this, comm));
  PetscCall(read_integrator(*this, comm));
  PetscCall(read_stepping(*this, comm));
  PetscCall(read_relaxation(*this, comm));
  PetscCall(read_scene_parameters(*this, comm));
  PetscCall(read_test_hooks(*this, comm));
  g_read = nullptr;
  PetscCall(sc->check(comm, *this));
  {
    const std::vector<std::string> takes = sc->parameters();
    for (const std::string &opt : scene_parameters_set)
      PetscCheck(std::find(takes.begin(), takes.end(), opt) != takes.end(), comm, PETSC_ERR_USER,
                 "%s: the %s scene does not take it (it takes: %s)", opt.c_str(), scene.c_str(),
                 takes.empty() ? "none" : join(takes).c_str());
    const bool moving = scene_velocity[0] != 0 || scene_velocity[1] != 0 || scene_velocity[2] != 0;
    if (moving && !sc->boosts()) {
      std::vector<std::string> boosted; // the scenes that do, from the scenes themselves
      for (const std::string &name : scene_names())
        if (make_scene(name)->boosts()) boosted.push_back(name);
      SETERRQ(comm, PETSC_ERR_USER, "-scene_velocity: the %s scene does not take a bulk velocity (these do: %s)",
              scene.c_str(), join(boosted).c_str());
    }
  }
  PetscCheck(scene_arrangement == "lattice" || sc->arranges(), comm, PETSC_ERR_USER,
             "-scene_arrangement %s: the %s scene places its particles itself (no lattice region to arrange)",
             scene_arrangement.c_str(), scene.c_str());
  const Arrangement &arr = Arrangement::of(*this);
  PetscCheck(arr.problem().empty(), comm, PETSC_ERR_USER, "%s", arr.problem().c_str());
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace sph
