#pragma once
// Restart and checkpoints (restart.cpp): a run resumed from a snapshot's /RestartState, the
// checkpoints written on the way, and kdk's cached end-of-step derivative across reorganisations.
#include "run/run_state.hpp"

namespace sph {
namespace run_detail {

template <int D> class RunRestart : RunContext {
public:
  explicit RunRestart(RunState<D> &r) : RunContext(r.comm, r.cfg, r.scene), r_(r) {}
  PetscErrorCode restart_setup();
  /// The run's scalars a restart takes back (the one list the writer and the reader both use).
  std::vector<RestartScalar> restart_scalars();
  PetscErrorCode restart_timeseries();
  /// kdk's cached end-of-step derivative: into the swarm (accel, du_dt, alpha_dt) before the
  /// particles are reorganised, and from there into the (new) TS.
  PetscErrorCode stash_kdk_cache(bool *valid);
  PetscErrorCode install_kdk_cache();
  PetscErrorCode checkpoint();

private:
  PetscErrorCode read_restart_particles(const SnapshotReader &r, long long start, long long count);
  PetscErrorCode read_restart_scalars(const SnapshotReader &r, double r_cut);
  RunState<D> &r_;
};

} // namespace run_detail
} // namespace sph
