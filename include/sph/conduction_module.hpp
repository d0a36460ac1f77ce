#pragma once
// Artificial conduction schemes as modules (docs/methods.md, -ac_type). A scheme is one file in
// src/physics/conduction/ that fills one ConductionModule, plus its line in conduction.def. What the
// rest of the code asks of a scheme comes from that table: its name and help, whether alpha_D is a
// per-particle state, whether it needs the gradient pass, the particle fields it keeps, its option
// defaults and its once-per-step update. Its pair term is one function of
// src/physics/pair_dissipation.hpp, chosen at compile time by the force pass (the enum value), so that
// the pair loop stays a branch-free template.
#include <petscsys.h>

#include <string>
#include <vector>

#include "sph/module_registry.hpp"

#include "sph/switch_module.hpp"

namespace sph {

struct Config;
class Particles;

enum class ACType {
#define SPH_CONDUCTION(E, id) E,
#include "sph/conduction.def"
#undef SPH_CONDUCTION
};

/// What a once-per-step update sees: the owned particles after the step, with the last evaluation's
/// fields, their internal energies, alpha_D (its state block) and the particles for its own fields.
struct ConductionStep {
  int n = 0;
  double dt = 0;
  const Config *cfg = nullptr;
  const double *H = nullptr, *u = nullptr, *vsig = nullptr;
  double *alpha_D = nullptr;
  Particles *parts = nullptr;
};

struct ConductionModule {
  const char *name;  // the -ac_type value
  const char *help;  // one phrase: what it is and its source
  bool alpha_state;  // alpha_D is a per-particle state variable (a block of the state Vec after alpha)
  bool gradients;    // needs the gradient pass (the Laplacian of u, the neighbours' largest alpha)
  std::vector<SwitchModule::Field> fields; // its own particle fields (alpha_D first when alpha_state)
  /// Its option defaults, applied before -ac_alpha etc. are read.
  void (*defaults)(Config &);
  /// Once per step after the integrator's step, or nullptr.
  PetscErrorCode (*update)(const ConductionStep &);
  /// Its own options (read whichever scheme the run uses), or nullptr.
  ModuleOptions options = nullptr;
};

#define SPH_CONDUCTION(E, id) extern const ConductionModule conduction_##id;
#include "sph/conduction.def"
#undef SPH_CONDUCTION

/// Every scheme in conduction.def order (the ACType values index it).
const std::vector<const ConductionModule *> &conduction_registry();
inline const ConductionModule &conduction_module(ACType t) {
  return *conduction_registry()[static_cast<int>(t)];
}
/// The -ac_type names, in registry order.
inline std::vector<std::string> conduction_names() { return registry_names(conduction_registry()); }

} // namespace sph
