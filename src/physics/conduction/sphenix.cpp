// SPHENIX conduction (Borrow et al. 2022): a per-particle alpha_D, raised by the Laplacian of u and
// decaying, limited by the neighbours' largest viscosity alpha (the gradient pass sums both); its pair
// term is k_sphenix in src/physics/pair_dissipation.hpp, its update sphenix_conduction_update in
// include/sph/viscosity.hpp.
#include "sph/conduction_module.hpp"
#include "sph/config.hpp"
#include "sph/particles.hpp"
#include "sph/viscosity.hpp"

namespace sph {
namespace {

void defaults(Config &c) {
  c.ac_alpha = 0.0;
}

PetscErrorCode update(const ConductionStep &s) {
  PetscFunctionBeginUser;
  double *lap, *amax;
  PetscCall(s.parts->get(field::laplace_u, &lap));
  PetscCall(s.parts->get(field::alpha_max_ngb, &amax));
  for (int i = 0; i < s.n; ++i)
    s.alpha_D[i] = sphenix_conduction_update(s.alpha_D[i], lap[i], s.u[i], s.vsig[i], s.H[i], s.dt, amax[i], *s.cfg);
  PetscCall(s.parts->restore(field::alpha_max_ngb, &amax));
  PetscCall(s.parts->restore(field::laplace_u, &lap));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode options(PetscOptionItems *PetscOptionsObject, MPI_Comm comm, Config &c) {
  PetscFunctionBeginUser;
  PetscCall(
      finite_real(PetscOptionsObject, comm, "-ac_beta", "SPHENIX conduction beta_D", "", c.ac_beta, &c.ac_beta));
  PetscCall(finite_real(PetscOptionsObject, comm, "-ac_alpha_max", "SPHENIX conduction alpha_D,max", "",
                        c.ac_alpha_max, &c.ac_alpha_max));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace

const ConductionModule conduction_sphenix = {
    "sphenix",
    "SPHENIX (Borrow et al. 2022): alpha_D per particle from the Laplacian of u",
    true,
    true,
    {{field::alpha_diff, 1, true, "DiffusionParameters"},
     {field::laplace_u, 1, false, nullptr},
     {field::alpha_max_ngb, 1, false, nullptr}},
    defaults,
    update,
    options};

} // namespace sph
