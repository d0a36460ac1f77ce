// Balsara (1995) switch: the constant alpha times f = |div v| / (|div v| + |curl v| + eps c/h), computed
// in the hydro's force pass (METHODS §4.3); no state of its own. Its eps (-av_balsara_epsilon) also
// serves the switches that multiply by the Balsara factor (SPHENIX).
#include "sph/config.hpp"
#include "sph/switch_module.hpp"

namespace sph {
namespace {

PetscErrorCode options(PetscOptionItems *PetscOptionsObject, MPI_Comm comm, Config &c) {
  PetscFunctionBeginUser;
  PetscCall(finite_real(PetscOptionsObject, comm, "-av_balsara_epsilon", "Balsara switch epsilon (in c/h)", "",
                        c.balsara_epsilon, &c.balsara_epsilon));
  PetscCheck(c.balsara_epsilon >= 0, comm, PETSC_ERR_USER, "-av_balsara_epsilon %g: must be >= 0", c.balsara_epsilon);
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace

const SwitchModule switch_balsara = {"balsara", "constant alpha times the Balsara (1995) shear limiter",
                                     false,     true,
                                     false,     {},
                                     nullptr,   nullptr,
                                     nullptr,   options};

} // namespace sph
