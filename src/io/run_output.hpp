#pragma once
// A run's snapshots and time series (output.cpp): what each kind of snapshot holds, the restart state
// it carries, the checkpoints kept, timeseries.csv.
#include "run/run_state.hpp"

namespace sph {
namespace run_detail {

template <int D> class RunOutput : public RunPart<D> {
public:
  using RunPart<D>::RunPart;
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
  using RunPart<D>::r_;
  using RunPart<D>::comm_;
  using RunPart<D>::cfg_;
  using RunPart<D>::scene_;
  using RunPart<D>::rank_;
  using RunPart<D>::size_;
};

} // namespace run_detail
} // namespace sph
