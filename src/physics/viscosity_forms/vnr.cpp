// von Neumann-Richtmyer-Landshoff: a bulk viscous pressure q = alpha B rho h |div v| (c + beta h |div v|)
// where div v < 0, from the matrix-corrected div v of the gradient pass (the form Hosono, Saitoh &
// Makino 2016 use for discs); beta = 2.
#include "sph/viscosity_module.hpp"

namespace sph {

const ViscosityModule viscosity_vnr = {"vnr", "von Neumann-Richtmyer-Landshoff bulk viscous pressure",
                                       [](double) { return 2.0; }, true, false};

} // namespace sph
