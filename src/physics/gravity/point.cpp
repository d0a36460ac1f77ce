// A point mass G M (-gravity_mass) at -gravity_centre with Plummer softening eps (-gravity_softening):
// a = -G M d / (|d|^2 + eps^2)^(3/2), Phi = -G M / sqrt(|d|^2 + eps^2), d = x - centre.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "sph/config.hpp"
#include "sph/gravity_module.hpp"
#include "sph/json.hpp"

namespace sph {
namespace {

template <int D> double accelerate_d(const Config &c, const double *x, double *a, double h_len) {
  double r2 = c.gravity_softening * c.gravity_softening, d[3] = {0, 0, 0};
  for (int k = 0; k < D; ++k) d[k] = x[k] - c.gravity_centre[k], r2 += d[k] * d[k];
  const double f = -c.gravity_mass / (r2 * std::sqrt(r2));
  for (int k = 0; k < D; ++k) a[k] += f * d[k];
  // C sqrt(r / |a|) = C sqrt(r^3 / GM) near the mass: a particle falling towards it must not cross the
  // distance to the singularity in one step (with h alone it did, and was flung out)
  return std::min(h_len, std::sqrt(r2));
}

double accelerate(const Config &c, int dim, const double *x, double *a, double h_len) {
  if (dim == 1) return accelerate_d<1>(c, x, a, h_len);
  return dim == 2 ? accelerate_d<2>(c, x, a, h_len) : accelerate_d<3>(c, x, a, h_len);
}

double potential(const Config &c, int dim, const double *x) {
  double r2 = c.gravity_softening * c.gravity_softening;
  for (int k = 0; k < dim; ++k) r2 += (x[k] - c.gravity_centre[k]) * (x[k] - c.gravity_centre[k]);
  return -c.gravity_mass / std::sqrt(r2);
}

std::string banner(const Config &c) {
  char g[160];
  std::snprintf(g, sizeof g, " gravity(point, GM = %g at %g,%g,%g, softening %g)", c.gravity_mass,
                c.gravity_centre[0], c.gravity_centre[1], c.gravity_centre[2], c.gravity_softening);
  return g;
}

void summary(const Config &c, Json &m) {
  m.set("gravity_mass", c.gravity_mass);
  m.set("gravity_softening", c.gravity_softening);
}

PetscErrorCode options(PetscOptionItems *PetscOptionsObject, MPI_Comm comm, Config &c) {
  PetscFunctionBeginUser;
  PetscCall(finite_real_array(PetscOptionsObject, comm, "-gravity_centre", "Point mass: position x,y,z", c.dim,
                              c.gravity_centre));
  PetscCall(finite_real(PetscOptionsObject, comm, "-gravity_mass", "Point mass: G M", "", c.gravity_mass,
                        &c.gravity_mass));
  PetscCall(bool_option(PetscOptionsObject, "-gravity_rotation_equilibrium",
                        "Discs: set v_phi from the measured radial acceleration at t = 0", &c.rotation_equilibrium));
  PetscCall(finite_real(PetscOptionsObject, comm, "-gravity_softening", "Point mass: Plummer softening length", "",
                        c.gravity_softening, &c.gravity_softening));
  PetscCheck(c.gravity_mass > 0 && std::isfinite(c.gravity_mass), comm, PETSC_ERR_USER,
             "-gravity_mass %g: must be > 0", c.gravity_mass);
  PetscCheck(c.gravity_softening >= 0, comm, PETSC_ERR_USER, "-gravity_softening %g: must be >= 0",
             c.gravity_softening);
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace

const GravityModule gravity_point = {"point", "a softened point mass -gravity_mass at -gravity_centre",
                                     accelerate, potential, banner, summary, options};

} // namespace sph
