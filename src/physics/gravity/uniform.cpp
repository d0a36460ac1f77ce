// Uniform gravity g (-gravity_g; the atmosphere and Rayleigh-Taylor scenes point it down the last
// axis): a = g, Phi = -g . x.
#include <cstdio>

#include "sph/config.hpp"
#include "sph/gravity_module.hpp"
#include "sph/json.hpp"

namespace sph {
namespace {

double accelerate(const Config &c, int dim, const double *x, double *a, double h_len) {
  for (int k = 0; k < dim; ++k) a[k] += c.gravity_g[k];
  return h_len;
}

double potential(const Config &c, int dim, const double *x) {
  double phi = 0;
  for (int k = 0; k < dim; ++k) phi -= c.gravity_g[k] * x[k];
  return phi;
}

std::string banner(const Config &c) {
  char g[160];
  std::snprintf(g, sizeof g, " gravity(uniform, g = %g,%g,%g)", c.gravity_g[0], c.gravity_g[1], c.gravity_g[2]);
  return g;
}

void summary(const Config &, Json &) {}

PetscErrorCode options(PetscOptionItems *PetscOptionsObject, MPI_Comm comm, Config &c) {
  PetscFunctionBeginUser;
  PetscCall(finite_real_array(PetscOptionsObject, comm, "-gravity_g", "Uniform gravity: acceleration gx,gy,gz",
                              c.dim, c.gravity_g));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace

const GravityModule gravity_uniform = {"uniform", "uniform acceleration -gravity_g", accelerate, potential,
                                       banner, summary, options};

} // namespace sph
