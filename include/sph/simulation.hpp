#pragma once
// The run: scene -> domain -> particles -> TS loop with migration, output and the run summary.
#include "sph/config.hpp"
#include "sph/scene.hpp"

namespace sph {

/// Runs a complete simulation for the configured scene (collective on comm).
PetscErrorCode run_simulation(MPI_Comm comm, const Config &cfg, const Scene &scene);

} // namespace sph
