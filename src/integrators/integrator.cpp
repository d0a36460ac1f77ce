#include "sph/integrator.hpp"

#include "integrators/kdk_data.hpp"
#include "sph/kdk_block.hpp"

#include <petsc/private/tsimpl.h>

#include <vector>

namespace sph {

namespace {

using kdk_detail::KDK;

PetscErrorCode TSSetUp_KDK(TS ts) {
  PetscFunctionBeginUser;
  KDK *k = static_cast<KDK *>(ts->data);
  if (!k->F) PetscCall(VecDuplicate(ts->vec_sol, &k->F));
  if (!k->W) PetscCall(VecDuplicate(ts->vec_sol, &k->W));
  PetscInt n;
  PetscCall(VecGetLocalSize(ts->vec_sol, &n));
  PetscCheck(k->n_position >= 0 && 2 * k->n_position <= n, PetscObjectComm((PetscObject)ts), PETSC_ERR_ARG_WRONGSTATE,
             "kdk: call TSKDKSetLayout() with the size of the position block");
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode TSReset_KDK(TS ts) {
  PetscFunctionBeginUser;
  KDK *k = static_cast<KDK *>(ts->data);
  PetscCall(VecDestroy(&k->F));
  PetscCall(VecDestroy(&k->W));
  k->valid = PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode TSDestroy_KDK(TS ts) {
  PetscFunctionBeginUser;
  PetscCall(TSReset_KDK(ts));
  delete static_cast<KDK *>(ts->data); // (a kdk_block's data derives from KDK)
  ts->data = nullptr;
  PetscFunctionReturn(PETSC_SUCCESS);
}

// v^{n+1/2} = v^n + dt/2 a^n; x^{n+1} = x^n + dt v^{n+1/2}; the force is evaluated at x^{n+1} with
// the predicted v* = v^{n+1/2} + dt/2 a^n (METHODS §4.8); v^{n+1} = v^{n+1/2} + dt/2 a^{n+1}.
// Every non-position entry (v, u, alpha, ...) is kicked the same way.
PetscErrorCode TSStep_KDK(TS ts) {
  PetscFunctionBeginUser;
  KDK *k = static_cast<KDK *>(ts->data);
  Vec U = ts->vec_sol;
  const PetscReal t = ts->ptime, dt = ts->time_step;
  PetscCall(TSPreStage(ts, t));
  if (!k->valid) {
    PetscCall(TSComputeRHSFunction(ts, t, U, k->F));
    k->valid = PETSC_TRUE;
  }
  PetscInt n;
  PetscCall(VecGetLocalSize(U, &n));
  const PetscInt nx = k->n_position;
  PetscScalar *u, *w;
  const PetscScalar *f;
  PetscCall(VecGetArray(U, &u));
  PetscCall(VecGetArray(k->W, &w));
  PetscCall(VecGetArrayRead(k->F, &f));
  for (PetscInt i = nx; i < n; ++i) u[i] += 0.5 * dt * f[i];
  if (k->drift) {
    k->vd.resize(static_cast<size_t>(nx));
    PetscCall(VecRestoreArrayRead(k->F, &f));
    PetscCall(VecRestoreArray(U, &u));
    PetscCall(k->drift(k->drift_ctx, U, dt, k->vd.data()));
    PetscCall(VecGetArray(U, &u));
    PetscCall(VecGetArrayRead(k->F, &f));
    for (PetscInt i = 0; i < nx; ++i) u[i] += dt * k->vd[i];
  } else {
    for (PetscInt i = 0; i < nx; ++i) u[i] += dt * u[nx + i];
  }
  for (PetscInt i = 0; i < nx; ++i) w[i] = u[i];
  for (PetscInt i = nx; i < n; ++i) w[i] = u[i] + 0.5 * dt * f[i];
  PetscCall(VecRestoreArrayRead(k->F, &f));
  PetscCall(VecRestoreArray(k->W, &w));
  PetscCall(VecRestoreArray(U, &u));
  PetscCall(TSComputeRHSFunction(ts, t + dt, k->W, k->F));
  PetscCall(VecGetArray(U, &u));
  PetscCall(VecGetArrayRead(k->F, &f));
  for (PetscInt i = nx; i < n; ++i) u[i] += 0.5 * dt * f[i];
  PetscCall(VecRestoreArrayRead(k->F, &f));
  PetscCall(VecRestoreArray(U, &u));
  PetscCall(TSPostStage(ts, t + dt, 0, &U));
  ts->ptime += dt;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode TSView_KDK(TS ts, PetscViewer viewer) {
  PetscFunctionBeginUser;
  PetscBool ascii;
  PetscCall(PetscObjectTypeCompare((PetscObject)viewer, PETSCVIEWERASCII, &ascii));
  if (ascii) PetscCall(PetscViewerASCIIPrintf(viewer, "  kick-drift-kick leapfrog (sph), 1 RHS per step\n"));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode TSCreate_KDK(TS ts) {
  PetscFunctionBeginUser;
  kdk_detail::install(ts, {TSSetUp_KDK, TSStep_KDK, TSReset_KDK, TSDestroy_KDK, TSView_KDK}, new KDK());
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace

void kdk_detail::install(TS ts, const KDKOps &ops, KDK *data) {
  ts->ops->setup = ops.setup;
  ts->ops->step = ops.step;
  ts->ops->reset = ops.reset;
  ts->ops->destroy = ops.destroy;
  ts->ops->view = ops.view;
  ts->default_adapt_type = TSADAPTNONE;
  ts->usessnes = PETSC_FALSE;
  ts->data = data;
}

PetscErrorCode kdk_detail::get_kdk(TS ts, KDK **k) {
  PetscFunctionBeginUser;
  PetscBool is, block;
  PetscCall(PetscObjectTypeCompare((PetscObject)ts, TSKDK, &is));
  PetscCall(PetscObjectTypeCompare((PetscObject)ts, TSKDKBLOCK, &block));
  *k = is || block ? static_cast<KDK *>(ts->data) : nullptr;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode register_kdk() {
  PetscFunctionBeginUser;
  static bool done = false;
  if (!done) PetscCall(TSRegister(TSKDK, TSCreate_KDK));
  if (!done) PetscCall(TSRegister(TSKDKBLOCK, TSCreate_KDKBlock));
  done = true;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode TSKDKSetLayout(TS ts, PetscInt n_position) {
  PetscFunctionBeginUser;
  KDK *k = nullptr;
  PetscCall(kdk_detail::get_kdk(ts, &k));
  if (k) k->n_position = n_position;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode TSKDKSetCachedRHS(TS ts, Vec F) {
  PetscFunctionBeginUser;
  KDK *k = nullptr;
  PetscCall(kdk_detail::get_kdk(ts, &k));
  if (!k) PetscFunctionReturn(PETSC_SUCCESS);
  if (!k->F) PetscCall(VecDuplicate(F, &k->F));
  PetscCall(VecCopy(F, k->F));
  k->valid = PETSC_TRUE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode TSKDKSetDrift(TS ts, KDKDrift drift, void *ctx) {
  PetscFunctionBeginUser;
  KDK *k = nullptr;
  PetscCall(kdk_detail::get_kdk(ts, &k));
  if (k) k->drift = drift, k->drift_ctx = ctx;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode TSKDKGetCachedRHS(TS ts, Vec *F, PetscBool *valid) {
  PetscFunctionBeginUser;
  KDK *k = nullptr;
  PetscCall(kdk_detail::get_kdk(ts, &k));
  *F = k ? k->F : nullptr;
  *valid = k ? k->valid : PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace sph
