// Standard density-energy SPH with grad-h terms (Springel & Hernquist 2002; its equations:
// FormulationEq<false> in src/physics/formulation.hpp).
#include "sph/formulation_module.hpp"

namespace sph {

const FormulationModule formulation_ssph = {"ssph", "density-energy SPH with grad-h terms", {}, nullptr};

} // namespace sph
