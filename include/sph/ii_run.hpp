#pragma once
// The Imaeda-Inutsuka velocity separation as a run drives it (the operator is Hydro's, the solver
// IISolver's, ii.hpp): the solves at the run's state, the drift of the kick-drift-kick step, the
// record of every solve (output_dir/ii_solver.csv), the noise warning, the first solve that did not
// converge since the last check, and the scheme's section of summary.json.
#include <petscvec.h>

#include <memory>
#include <string>

#include "sph/ii.hpp"
#include "sph/json.hpp"
#include "sph/particles.hpp"

namespace sph {

/// The moment of the run a solve belongs to (its record's step and time).
struct RunMoment {
  long long step;
  double t;
};

template <int D> class IIRun {
public:
  IIRun(MPI_Comm comm, const Config &cfg, Hydro<D> &hydro, Particles &parts);
  /// Creates the solver (reads the -ii_ksp_*/-ii_snes_* options); append: a restart, whose records
  /// continue the run's ii_solver.csv.
  PetscErrorCode create(bool append);
  /// One regularised solve at positions x (support radii H) for n owned particles: out ~ S^-1 rhs (out
  /// holds the guess). div, curl: the fluid velocity's, from the last evaluation (-ii_lambda_mode
  /// compression).
  PetscErrorCode solve(RunMoment when, int n, const double *x, const double *rhs, const double *u,
                       const double *m, const double *H, const double *c, const double *div,
                       const double *curl, double *out);
  /// The particle velocities V for the state U (positions frozen) into vd (may be null) and the
  /// ii_velocity field; dt > 0 with -ii_level 1: V solved with the positions x + dt V implicit.
  PetscErrorCode drift(RunMoment when, int n, Vec U, PetscScalar *vd, double dt);
  /// From now on the records go to DIR/ii_solver.csv (the set-up solves' records wait for it).
  PetscErrorCode set_output_dir(const std::string &dir);
  /// The first solve that did not converge since the last call ("" if none); records written first.
  PetscErrorCode take_failure(std::string *why);
  IISolver<D> &solver() { return *solver_; }
  /// summary.json's "velocity_separation" and the method's entry.
  void summary(Json &v, Json &method) const;

private:
  PetscErrorCode record(RunMoment when);
  PetscErrorCode write_rows();
  MPI_Comm comm_;
  int rank_ = 0;
  const Config &cfg_;
  Hydro<D> &hydro_;
  Particles &parts_;
  std::unique_ptr<IISolver<D>> solver_;
  std::string dir_;             // where ii_solver.csv goes ("" until the run has its directory)
  bool header_ = false;         // ii_solver.csv has its header (a restart appends)
  bool noise_warned_ = false;   // sigma_V > 1 reported once
  std::string failure_;         // the first solve that did not converge since the last check
  std::string rows_;            // records not yet written
};

} // namespace sph
