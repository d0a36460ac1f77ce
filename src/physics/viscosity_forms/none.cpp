// No artificial viscosity.
#include "sph/viscosity_module.hpp"

namespace sph {

const ViscosityModule viscosity_none = {"none", "no artificial viscosity", [](double) { return 3.0; }, false, false};

} // namespace sph
