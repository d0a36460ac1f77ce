// Cullen & Dehnen (2010) switch (METHODS §4.5): the gradient pass computes the local alpha from the
// time derivative of the matrix-corrected div v, the limiter R and the signal velocity (alpha_loc,
// vsig_cd); once per step alpha rises to alpha_loc at once or decays towards it.
#include <cmath>

#include "sph/config.hpp"
#include "sph/particles.hpp"
#include "sph/switch_module.hpp"
#include "sph/viscosity.hpp"

namespace sph {
namespace {

void defaults(Config &c) {
  c.av_alpha_initial = 0.0;
}

PetscErrorCode update(const SwitchStep &s) {
  PetscFunctionBeginUser;
  double *aloc, *vcd;
  PetscCall(s.parts->get(field::alpha_loc, &aloc));
  PetscCall(s.parts->get(field::vsig_cd, &vcd));
  for (int i = 0; i < s.n; ++i)
    s.alpha[i] = std::fmax(cullen_dehnen_update(s.alpha[i], aloc[i], s.dt, s.H[i], vcd[i], s.cfg->av_decay),
                           s.cfg->av_alpha_min);
  PetscCall(s.parts->restore(field::vsig_cd, &vcd));
  PetscCall(s.parts->restore(field::alpha_loc, &aloc));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace

const SwitchModule switch_cullen_dehnen = {
    "cullen_dehnen",
    "Cullen & Dehnen (2010): alpha from d(div v)/dt with a shear limiter",
    true,
    false,
    true,
    {{field::accel_prev, 0, true, nullptr},
     {field::alpha_loc, 1, false, nullptr},
     {field::vsig_cd, 1, false, nullptr}},
    defaults,
    nullptr,
    update};

} // namespace sph
