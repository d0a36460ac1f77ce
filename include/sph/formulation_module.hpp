#pragma once
// SPH formulations as modules (docs/methods.md, -sph_formulation). A formulation is one file in
// src/physics/formulations/ filling one FormulationModule (its name, help and particle fields) plus
// its line in formulations.def. Its equations -- the pair sums' weight, the grad-h factor, the
// pressure, the momentum equation's factor -- are FormulationEq<DI> in src/physics/formulation.hpp,
// chosen at compile time by the passes, so that the pair loops stay branch-free templates.
#include <string>
#include <vector>

#include "sph/module_registry.hpp"

#include "sph/switch_module.hpp"

namespace sph {

enum class Formulation {
#define SPH_FORMULATION(E, id) E,
#include "sph/formulations.def"
#undef SPH_FORMULATION
};

struct FormulationModule {
  const char *name; // the -sph_formulation value
  const char *help; // one phrase: what it is and its source
  std::vector<SwitchModule::Field> fields; // its own particle fields
  const char *cold_gas_remedy;             // what to try when u goes non-finite (nullptr: nothing)
};

#define SPH_FORMULATION(E, id) extern const FormulationModule formulation_##id;
#include "sph/formulations.def"
#undef SPH_FORMULATION

/// Every formulation in formulations.def order (the Formulation values index it).
const std::vector<const FormulationModule *> &formulation_registry();
inline const FormulationModule &formulation_module(Formulation f) {
  return *formulation_registry()[static_cast<int>(f)];
}
/// The -sph_formulation names, in registry order.
inline std::vector<std::string> formulation_names() { return registry_names(formulation_registry()); }

} // namespace sph
