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

std::vector<std::string> conduction_names() {
  std::vector<std::string> n;
  for (const ConductionModule *m : conduction_registry()) n.push_back(m->name);
  return n;
}

} // namespace sph
