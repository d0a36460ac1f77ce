// The switch registry, generated from include/sph/switches.def.
#include "sph/switch_module.hpp"

namespace sph {

const std::vector<const SwitchModule *> &switch_registry() {
  static const std::vector<const SwitchModule *> r = {
#define SPH_SWITCH(E, id) &switch_##id,
#include "sph/switches.def"
#undef SPH_SWITCH
  };
  return r;
}

} // namespace sph
