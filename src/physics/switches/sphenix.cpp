// SPHENIX switch (Borrow et al. 2022; METHODS §4.6): alpha from the rate of change of div v over the
// last step, with the Balsara factor applied in the viscosity.
#include "sph/config.hpp"
#include "sph/particles.hpp"
#include "sph/switch_module.hpp"
#include "sph/viscosity.hpp"

namespace sph {
namespace {

PetscErrorCode update(const SwitchStep &s) {
  PetscFunctionBeginUser;
  const Config &cfg = *s.cfg;
  double *dprev;
  PetscCall(s.parts->get(field::div_v_step, &dprev));
  for (int i = 0; i < s.n; ++i) {
    s.alpha[i] = sphenix_update(s.alpha[i], s.div[i], dprev[i], s.dt, s.c[i], s.H[i], cfg.av_alpha_min,
                                cfg.av_alpha_max, cfg.av_decay);
    dprev[i] = s.div[i];
  }
  PetscCall(s.parts->restore(field::div_v_step, &dprev));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace

const SwitchModule switch_sphenix = {
    "sphenix", "SPHENIX (Borrow et al. 2022): alpha from d(div v)/dt, times the Balsara factor",
    true,      true,
    false,     {{field::div_v_step, 1, true, nullptr}},
    nullptr,   nullptr,
    update};

} // namespace sph
