#pragma once
// Viscosity switches as modules (METHODS §4.3-4.6, §4.9). A switch is one file in
// src/physics/switches/ that fills one SwitchModule, plus its line in switches.def. What the rest of
// the code asks of a switch comes from that table: its name and help, whether alpha is a per-particle
// state, whether the viscosity multiplies alpha by the Balsara factor, whether it needs the gradient
// pass, the particle fields it keeps, its option defaults, and its rate (an ODE the integrator
// advances) or its once-per-step update. The indicators that live inside the pair loops (the
// Cullen-Dehnen and compression sums of the gradient pass) stay in the hydro passes, selected by the
// switch's enum value, so that the loops stay branch-free templates.
#include <petscsys.h>

#include <string>
#include <vector>

#include "sph/module_registry.hpp"
#include "sph/option_readers.hpp"

namespace sph {

struct Config;
class Particles;

enum class AVSwitch {
#define SPH_SWITCH(E, id) E,
#include "sph/switches.def"
#undef SPH_SWITCH
};

/// What a once-per-step update sees: the owned particles after the step, with the last evaluation's
/// fields, alpha (its state block, when alpha_state) and the particles for the switch's own fields.
struct SwitchStep {
  int n = 0, dim = 0;
  double dt = 0;
  const Config *cfg = nullptr;
  const double *H = nullptr, *c = nullptr, *div = nullptr, *curl = nullptr, *vsig = nullptr;
  double *alpha = nullptr;
  Particles *parts = nullptr;
};

struct SwitchModule {
  const char *name; // the -av_switch value
  const char *help; // one phrase: what it is and its source
  bool alpha_state; // alpha is a per-particle state variable (a block of the state Vec)
  bool balsara;     // the viscosity uses alpha times the Balsara (1995) factor
  bool gradients;   // needs the gradient pass (matrix-corrected velocity gradient)
  /// Its own particle fields: name, components (0: the dimension), whether the restart state keeps it
  /// (state carried from step to step), and its snapshot dataset name (nullptr: not written).
  struct Field {
    const char *name;
    int components;
    bool restart;
    const char *snapshot;
  };
  std::vector<Field> fields;
  /// Its option defaults (alpha bounds, decay, initial alpha), applied before -av_alpha_min etc. are read.
  void (*defaults)(Config &);
  /// d alpha / dt in every evaluation (an ODE the integrator advances), or nullptr.
  double (*rate)(double alpha, double div, double c, double H, const Config &);
  /// Once per step after the integrator's step, or nullptr.
  PetscErrorCode (*update)(const SwitchStep &);
  /// Its own options (read whichever switch the run uses), or nullptr.
  ModuleOptions options = nullptr;
};

#define SPH_SWITCH(E, id) extern const SwitchModule switch_##id;
#include "sph/switches.def"
#undef SPH_SWITCH

/// Every switch in switches.def order (the AVSwitch values index it).
const std::vector<const SwitchModule *> &switch_registry();
inline const SwitchModule &switch_module(AVSwitch s) {
  return *switch_registry()[static_cast<int>(s)];
}
/// The -av_switch names, in registry order.
inline std::vector<std::string> switch_names() { return registry_names(switch_registry()); }

} // namespace sph
