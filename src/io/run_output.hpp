#pragma once
// A run's snapshots and time series (output.cpp): what each kind of snapshot holds, the restart state
// it carries, the checkpoints kept, timeseries.csv.
#include "run/run_state.hpp"

namespace sph {
namespace run_detail {

template <int D> class RunOutput : RunContext {
public:
  explicit RunOutput(RunState<D> &r) : RunContext(r.comm, r.cfg, r.scene), r_(r) {}
  PetscErrorCode write_output(Output kind);
  PetscErrorCode write_timeseries();

private:
  PetscErrorCode copy_fields(std::vector<std::vector<double>> *saved, bool back);
  PetscErrorCode kdk_cache(std::vector<double> *kdk_rhs);
  struct EvalTimes { // the loop's evaluation times and body-force bound, saved around an output
    double dt_body, t_last, t_prev;
  };
  PetscErrorCode snapshot_header(bool regular, const HydroStats &ms, double r_cut, EvalTimes ev,
                                 long long rhs_evals, bool kdk_valid, SnapshotHeader *h);
  void restart_fields(const std::vector<std::vector<double>> &saved, const std::vector<double> &kdk_rhs,
                      std::vector<SnapshotField> *fields);
  void rotate_checkpoints(const std::string &path);
  RunState<D> &r_;
};

} // namespace run_detail
} // namespace sph
