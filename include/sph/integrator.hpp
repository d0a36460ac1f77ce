#pragma once
// Time integration through PETSc TS (DESIGN §7). We register a kick-drift-kick leapfrog as TS type
// "kdk": the state is blocked [x | v | scalars], the first block is drifted with the half-kicked
// velocities, everything else is kicked. One RHS evaluation per step: the end-of-step derivative is
// cached and is the next step's first kick.
#include <petscts.h>

#include "sph/common.hpp"

namespace sph {

inline constexpr const char *TSKDK = "kdk";

/// Registers the "kdk" TS type (idempotent).
PetscErrorCode register_kdk();
/// Tells a kdk TS how many local entries belong to the position block (= the velocity block).
PetscErrorCode TSKDKSetLayout(TS ts, PetscInt n_position);
/// Sets or gets the cached derivative at the current state (so a recreated TS needs no extra RHS).
/// F has the layout of the solution; only its kicked part (after the position block) is used.
PetscErrorCode TSKDKSetCachedRHS(TS ts, Vec F);
PetscErrorCode TSKDKGetCachedRHS(TS ts, Vec *F, PetscBool *valid);
/// Drift velocity other than the state's velocity block (Imaeda-Inutsuka: positions move with the
/// particle velocity V, solved from the half-kicked fluid velocity): drift(ctx, U, dt, vd) fills the
/// n_position entries of vd from the state U at the start of the drift of length dt.
using KDKDrift = PetscErrorCode (*)(void *ctx, Vec U, PetscReal dt, PetscScalar *vd);
PetscErrorCode TSKDKSetDrift(TS ts, KDKDrift drift, void *ctx);

} // namespace sph
