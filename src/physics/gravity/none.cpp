// No external gravity: the run never calls the field (Simulation's body_ is false).
#include "sph/gravity_module.hpp"

namespace sph {

const GravityModule gravity_none = {"none", "no external field", nullptr, nullptr, nullptr, nullptr};

} // namespace sph
