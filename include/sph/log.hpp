#pragma once
// PETSc log events, one per phase (DESIGN §11), so -log_view shows where time goes.
#include <petsclog.h>

#include "sph/common.hpp"

namespace sph {

struct LogEvents {
  PetscLogEvent bin = 0, halo = 0, density = 0, force = 0, integrate = 0, migrate = 0, output = 0, sort = 0;
};

/// The registered events (valid after register_log_events()).
LogEvents &log_events();
PetscErrorCode register_log_events();

} // namespace sph
