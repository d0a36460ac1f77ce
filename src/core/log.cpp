#include "sph/log.hpp"

namespace sph {

LogEvents &log_events() {
  static LogEvents e;
  return e;
}

PetscErrorCode register_log_events() {
  PetscFunctionBeginUser;
  static bool done = false;
  if (done) PetscFunctionReturn(PETSC_SUCCESS);
  PetscClassId cid;
  PetscCall(PetscClassIdRegister("SPH", &cid));
  LogEvents &e = log_events();
  PetscCall(PetscLogEventRegister("SPHBin", cid, &e.bin));
  PetscCall(PetscLogEventRegister("SPHHalo", cid, &e.halo));
  PetscCall(PetscLogEventRegister("SPHDensity", cid, &e.density));
  PetscCall(PetscLogEventRegister("SPHForce", cid, &e.force));
  PetscCall(PetscLogEventRegister("SPHIntegrate", cid, &e.integrate));
  PetscCall(PetscLogEventRegister("SPHMigrate", cid, &e.migrate));
  PetscCall(PetscLogEventRegister("SPHSort", cid, &e.sort));
  PetscCall(PetscLogEventRegister("SPHOutput", cid, &e.output));
  done = true;
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace sph
