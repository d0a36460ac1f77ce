#pragma once
// A run's summary.json and its closing lines (summary.cpp): the scene's errors, conservation, the
// method, the integrator's cost, the time per phase.
#include "run/run_state.hpp"

namespace sph {
namespace run_detail {

template <int D> class RunSummary : RunContext {
public:
  explicit RunSummary(RunState<D> &r) : RunContext(r.comm, r.cfg, r.scene), r_(r) {}
  PetscErrorCode write_summary();

private:
  void summary_method(Json &m, const HydroStats &s) const;
  PetscErrorCode summary_integrator(Json &it, Json &m, double wall) const;
  void summary_conservation(Json &c, const Totals &fin) const;
  PetscErrorCode summary_block(Json &b, Json &m, const KDKBlockStats &st) const;
  PetscErrorCode write_json_file(const std::string &path, const Json &j) const;
  PetscErrorCode print_phase_times(double wall) const;
  RunState<D> &r_;
};

} // namespace run_detail
} // namespace sph
