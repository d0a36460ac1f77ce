// The conduction registry, generated from include/sph/conduction.def.
#include "sph/conduction_module.hpp"

namespace sph {

const std::vector<const ConductionModule *> &conduction_registry() {
  static const std::vector<const ConductionModule *> r = {
#define SPH_CONDUCTION(E, id) &conduction_##id,
#include "sph/conduction.def"
#undef SPH_CONDUCTION
  };
  return r;
}

} // namespace sph
