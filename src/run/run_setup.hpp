#pragma once
// The initial state of a run (setup.cpp): the scene's particles on their ranks, the fields the
// modules need, the state vector and its mapping to the swarm, the decomposition and its rebuilds.
#include "run/run_state.hpp"

namespace sph {
namespace run_detail {

template <int D> class RunSetup : RunContext {
public:
  explicit RunSetup(RunState<D> &r) : RunContext(r.comm, r.cfg, r.scene), r_(r) {}
  PetscErrorCode setup();
  PetscErrorCode count_scene(double *hmax, long long *count);
  void own_particles(std::vector<ParticleInit> *mine);
  PetscErrorCode warn_h_capped();
  PetscErrorCode initial_velocities();
  PetscErrorCode check_particles(const std::vector<ParticleInit> &p);
  PetscErrorCode register_fields();
  PetscErrorCode init_module_state();
  PetscErrorCode create_state();
  /// The swarm's fields into the state vector U, and back.
  PetscErrorCode pack();
  PetscErrorCode unpack();
  /// Re-sorts the particles into cells, with migration between ranks and a rebalance when asked.
  PetscErrorCode rebuild(bool migrate, bool rebalance = false);
  PetscErrorCode balanced_domain();

private:
  RunState<D> &r_;
};

} // namespace run_detail
} // namespace sph
