// FIRE's velocity mixing and step control (sph/fire.hpp; Bitzek et al. 2006, their Eq. 1 and the rules
// after it), on the global vectors of velocity and force of every rank.
#include "sph/fire.hpp"

#include <algorithm>
#include <cmath>

namespace sph {

PetscErrorCode Fire::after_step(MPI_Comm comm, int n_particles, int dim, double *v, const double *a, double *a_rms) {
  PetscFunctionBeginUser;
  const int nv = n_particles * dim;
  double s[4] = {0, 0, 0, static_cast<double>(n_particles)}; // F.v, |v|^2, |F|^2, particles
  for (int i = 0; i < nv; ++i) s[0] += a[i] * v[i], s[1] += v[i] * v[i], s[2] += a[i] * a[i];
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, s, 4, MPI_DOUBLE, MPI_SUM, comm));
  *a_rms = s[3] > 0 ? std::sqrt(s[2] / s[3]) : 0.0;
  if (s[0] > 0) {
    // v <- (1 - alpha) v + alpha |v| F / |F|
    const double mix = s[2] > 0 ? alpha_ * std::sqrt(s[1] / s[2]) : 0.0;
    for (int i = 0; i < nv; ++i) v[i] = (1 - alpha_) * v[i] + mix * a[i];
    if (++positive_ > kMinSteps) scale_ = std::min(scale_ * kGrow, scale_max_), alpha_ *= kAlphaShrink;
  } else {
    std::fill(v, v + nv, 0.0);
    scale_ *= kShrink, alpha_ = kAlphaStart, positive_ = 0;
    ++stops_;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace sph
