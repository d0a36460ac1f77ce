// No artificial conduction.
#include "sph/conduction_module.hpp"

namespace sph {

const ConductionModule conduction_none = {"none", "no artificial conduction", false, false, {}, nullptr, nullptr};

} // namespace sph
