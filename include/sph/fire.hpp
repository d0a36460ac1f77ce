#pragma once
// FIRE, the fast inertial relaxation engine (Bitzek, Koskinen, Gähler, Moseler & Gumbsch 2006, PRL 97,
// 170201), for glass making (-relax_fire, scripts/make_glass): the run's own leapfrog steps, with the
// velocities turned towards the force after each step and the step grown while the power F.v stays
// positive; when it turns negative the motion stops and the step shrinks. Damped motion (-relax_damping)
// relaxes the stiff modes of a glass but crawls along its soft ones (rearrangements at nearly uniform
// density); FIRE's inertia carries it down those.
#include <mpi.h>
#include <petscsys.h>

#include "sph/common.hpp"

namespace sph {

class Fire {
public:
  /// scale_max: the largest step as a multiple of the explicit (CFL, force) bound.
  explicit Fire(double scale_max) : scale_max_(scale_max) {}
  /// The next step as a multiple of the explicit bound.
  double scale() const { return scale_; }
  /// After a step: v the n_particles x dim velocities (mixed in place), a the accelerations at the
  /// step's end; a_rms returns the rms |a| over all particles of all ranks (collective).
  PetscErrorCode after_step(MPI_Comm comm, int n_particles, int dim, double *v, const double *a, double *a_rms);
  long long stops() const { return stops_; }

private:
  // Bitzek et al.'s parameters: N_min, f_inc, f_dec, alpha_start, f_alpha.
  static constexpr int kMinSteps = 5;
  static constexpr double kGrow = 1.1, kShrink = 0.5, kAlphaStart = 0.1, kAlphaShrink = 0.99;
  double scale_max_;
  double scale_ = 1.0, alpha_ = kAlphaStart;
  int positive_ = 0; // steps since the power was last negative
  long long stops_ = 0;
};

} // namespace sph
