// The viscosity-form registry, generated from include/sph/viscosity_forms.def.
#include "sph/viscosity_module.hpp"

namespace sph {

const std::vector<const ViscosityModule *> &viscosity_registry() {
  static const std::vector<const ViscosityModule *> r = {
#define SPH_VISCOSITY(E, id) &viscosity_##id,
#include "sph/viscosity_forms.def"
#undef SPH_VISCOSITY
  };
  return r;
}

} // namespace sph
