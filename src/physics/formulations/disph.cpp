// Density-independent (pressure-energy) SPH (Saitoh & Makino 2013; Hopkins 2013): the pair sums weigh
// U = m u, the energy density q = sum_j U_j W_ij replaces rho in the pressure (its equations:
// FormulationEq<true> in src/physics/formulation.hpp). q is written to the snapshots.
#include "sph/formulation_module.hpp"
#include "sph/particles.hpp"

namespace sph {

const FormulationModule formulation_disph = {"disph",
                                             "pressure-energy (density-independent) SPH",
                                             {{field::energy_density, 1, false, "EnergyDensity"}},
                                             ", or use -sph_formulation ssph for cold gas"};

} // namespace sph
