// Price (2008) artificial conduction with the constant coefficient -ac_alpha and the pressure signal
// velocity (its pair term: k_price08 in src/physics/pair_dissipation.hpp); no state of its own.
#include "sph/conduction_module.hpp"

namespace sph {

const ConductionModule conduction_price08 = {
    "price08", "Price (2008): constant alpha_u, pressure signal velocity", false, false, {}, nullptr, nullptr};

} // namespace sph
