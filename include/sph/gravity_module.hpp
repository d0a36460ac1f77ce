#pragma once
// External gravity fields as modules (docs/methods.md, -gravity). A field is one file in src/physics/gravity/ that
// fills one GravityModule, plus its line in gravity.def: its acceleration and potential, the length
// its force time-step criterion uses, what it writes to the banner and summary.json, and its own
// options (-gravity_g, -gravity_mass, ...: read in the scene-geometry group, after the scene has set
// their defaults).
#include <string>
#include <vector>

#include "sph/module_registry.hpp"
#include "sph/option_readers.hpp"

namespace sph {

struct Config;
class Json;

enum class Gravity {
#define SPH_GRAVITY(E, id) E,
#include "sph/gravity.def"
#undef SPH_GRAVITY
};

struct GravityModule {
  const char *name; // the -gravity value
  const char *help; // one phrase
  /// Adds the acceleration at position x (dim components) to a; returns the length of the force
  /// criterion dt = C sqrt(len / |a|), given the kernel's length h_len.
  double (*accelerate)(const Config &, int dim, const double *x, double *a, double h_len);
  /// The potential per unit mass at x.
  double (*potential)(const Config &, int dim, const double *x);
  /// Its entry on the banner's module line (" gravity(...)").
  std::string (*banner)(const Config &);
  /// Its entries in summary.json's "method" (beside "gravity": the name).
  void (*summary)(const Config &, Json &method);
  /// Its own options (read whichever field the run uses, after -dim), or nullptr.
  ModuleOptions options = nullptr;
};

#define SPH_GRAVITY(E, id) extern const GravityModule gravity_##id;
#include "sph/gravity.def"
#undef SPH_GRAVITY

/// Every field in gravity.def order (the Gravity values index it).
const std::vector<const GravityModule *> &gravity_registry();
inline const GravityModule &gravity_module(Gravity g) { return *gravity_registry()[static_cast<int>(g)]; }
/// The -gravity names, in registry order.
inline std::vector<std::string> gravity_names() { return registry_names(gravity_registry()); }

} // namespace sph
