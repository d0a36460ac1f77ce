// -sph_regularise shift: the particle shift after a step and its first-order field correction
// (sph/regularise.hpp; Lind, Xu, Stansby & Rogers 2012, J. Comput. Phys. 231, 1499).
#include "run/simulation_impl.hpp"

namespace sph {
namespace run_detail {

template <int D> PetscErrorCode RhsDriver<D>::shift_particles() {
  PetscFunctionBeginUser;
  std::vector<double> k; // per particle: g (D), grad u (D), grad v (D x D)
  r_.hydro.kernel_sums(k, true);
  constexpr int S = D + D + D * D;
  PetscCheck(static_cast<int>(k.size()) == S * r_.n, comm_, PETSC_ERR_PLIB,
             "-sph_regularise shift: the last evaluation's particles are not the state's");
  double *u, *H, *m, *rho, *fx = nullptr;
  PetscCall(VecGetArray(r_.U, &u));
  PetscCall(r_.parts.get(field::H, &H));
  PetscCall(r_.parts.get(field::mass, &m));
  PetscCall(r_.parts.get(field::rho, &rho));
  if (r_.n_fixed > 0) PetscCall(r_.parts.get(field::fixed, &fx));
  const double beta = cfg_.regularise_strength;
  for (int i = 0; i < r_.n; ++i) {
    if (fx && fx[i] != 0.0) continue;
    const double *g = &k[static_cast<size_t>(S) * i];
    double dx[D], len2 = 0;
    for (int a = 0; a < D; ++a) dx[a] = -beta * H[i] * H[i] * g[a], len2 += dx[a] * dx[a];
    const double cap = 0.25 * std::pow(m[i] / rho[i], 1.0 / D);
    if (len2 > cap * cap)
      for (int a = 0; a < D; ++a) dx[a] *= cap / std::sqrt(len2);
    double *x = u + D * i, *v = u + D * r_.n + D * i, *e = u + 2 * D * r_.n + i;
    for (int a = 0; a < D; ++a) {
      x[a] += dx[a];
      *e += g[D + a] * dx[a];
      for (int c = 0; c < D; ++c) v[c] += g[2 * D + D * c + a] * dx[a];
    }
  }
  if (fx) PetscCall(r_.parts.restore(field::fixed, &fx));
  PetscCall(r_.parts.restore(field::rho, &rho));
  PetscCall(r_.parts.restore(field::mass, &m));
  PetscCall(r_.parts.restore(field::H, &H));
  PetscCall(VecRestoreArray(r_.U, &u));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template PetscErrorCode RhsDriver<1>::shift_particles();
template PetscErrorCode RhsDriver<2>::shift_particles();
template PetscErrorCode RhsDriver<3>::shift_particles();

} // namespace run_detail
} // namespace sph
