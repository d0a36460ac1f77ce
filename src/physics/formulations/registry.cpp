// The formulation registry, generated from include/sph/formulations.def.
#include "sph/formulation_module.hpp"

namespace sph {

const std::vector<const FormulationModule *> &formulation_registry() {
  static const std::vector<const FormulationModule *> r = {
#define SPH_FORMULATION(E, id) &formulation_##id,
#include "sph/formulations.def"
#undef SPH_FORMULATION
  };
  return r;
}

} // namespace sph
