// Monaghan (1997): the pair term from the signal velocity v_sig = c_i + c_j - beta w_ij with beta = 3
// (pi_monaghan97 in src/physics/pair_dissipation.hpp; METHODS §4.2).
#include "sph/viscosity_module.hpp"

namespace sph {

const ViscosityModule viscosity_monaghan97 = {"monaghan97", "Monaghan (1997), signal-velocity form",
                                              [](double) { return 3.0; }, false, true};

} // namespace sph
