#pragma once
// How the code reads an option (src/run/config.cpp): every reader checks the value (a missing or
// unparsable one, a non-finite real, a vector with the wrong number of components is an error naming
// the option) and records what it read for the snapshots' /Parameters. The option groups and the
// modules' own option hooks (module_registry.hpp) read through these.
#include <petscsys.h>

#include <vector>

#include "sph/common.hpp"

namespace sph {

struct Config;

PetscErrorCode bool_option(PetscOptionItems *PetscOptionsObject, const char *opt, const char *help, bool *value);
PetscErrorCode int_option(PetscOptionItems *PetscOptionsObject, const char *opt, const char *help,
                          const char *man, PetscInt *value);
/// A real option that must be a finite number; *given (if asked) says whether the options set it.
PetscErrorCode finite_real(PetscOptionItems *PetscOptionsObject, MPI_Comm comm, const char *opt,
                           const char *help, const char *man, PetscReal cur, PetscReal *value,
                           bool *given = nullptr);
/// A vector option of a dim-dimensional run: dim components, or three with the ones beyond dim zero.
PetscErrorCode finite_real_array(PetscOptionItems *PetscOptionsObject, MPI_Comm comm, const char *opt,
                                 const char *help, int dim, PetscReal *value);

/// A module's own options, read inside its option group (PetscOptionsBegin ... End of the caller).
using ModuleOptions = PetscErrorCode (*)(PetscOptionItems *PetscOptionsObject, MPI_Comm comm, Config &c);

/// Every module's own options of a registry, in registry order, whichever module the run uses: -help
/// lists them all and an option of a module that is off is read (not refused as unknown).
template <class M>
PetscErrorCode read_module_options(const std::vector<const M *> &registry, PetscOptionItems *PetscOptionsObject,
                                   MPI_Comm comm, Config &c) {
  PetscFunctionBeginUser;
  for (const M *m : registry)
    if (m->options) PetscCall(m->options(PetscOptionsObject, comm, c));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace sph
