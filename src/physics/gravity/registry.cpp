// The gravity registry, generated from include/sph/gravity.def.
#include "sph/gravity_module.hpp"

namespace sph {

const std::vector<const GravityModule *> &gravity_registry() {
  static const std::vector<const GravityModule *> r = {
#define SPH_GRAVITY(E, id) &gravity_##id,
#include "sph/gravity.def"
#undef SPH_GRAVITY
  };
  return r;
}

} // namespace sph
