// Monaghan & Gingold (1983): Pi = (-alpha c mu + beta mu^2) / rho with beta = 2 alpha
// (pi_monaghan_gingold in src/physics/pair_dissipation.hpp; METHODS §4.1).
#include "sph/viscosity_module.hpp"

namespace sph {

const ViscosityModule viscosity_mg = {"mg", "Monaghan & Gingold (1983), with beta = 2 alpha",
                                      [](double alpha) { return 2.0 * alpha; }, false, true};

} // namespace sph
