#pragma once
// The data of a kdk TS, shared by the two kick-drift-kick types (integrator.cpp: kdk, one step for
// every particle; kdk_block.cpp: individual power-of-two steps). The cached derivative travels from
// one TS object to the next (TSKDKGetCachedRHS / TSKDKSetCachedRHS) whichever of the two it is.
#include <petscts.h>

#include <vector>

#include "sph/integrator.hpp"

namespace sph {
namespace kdk_detail {

struct KDK {
  virtual ~KDK() = default;
  Vec F = nullptr;     // derivative at the current solution (valid after the first step)
  Vec W = nullptr;     // predictor state for the end-of-step evaluation
  PetscBool valid = PETSC_FALSE;
  PetscInt n_position = -1;
  KDKDrift drift = nullptr;
  void *drift_ctx = nullptr;
  std::vector<PetscScalar> vd;
};

/// The kdk data of a kdk or kdk_block TS; nullptr for any other type.
PetscErrorCode get_kdk(TS ts, KDK **k);

/// A kdk-family TS type's operations.
struct KDKOps {
  PetscErrorCode (*setup)(TS), (*step)(TS), (*reset)(TS), (*destroy)(TS);
  PetscErrorCode (*view)(TS, PetscViewer);
};
/// Fills a TS of the family: its operations and data (explicit: no adaptor, no SNES).
void install(TS ts, const KDKOps &ops, KDK *data);

} // namespace kdk_detail
} // namespace sph
