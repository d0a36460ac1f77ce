// The seed talk's compression-only switch (METHODS §4.9): the gradient pass gives the indicator
// I = -lambda_1 / (|lambda_2| + |lambda_3| + omega/2 + eps c/H) and the Mach number of the compression;
// once per step a hysteresis turns alpha on (alpha_max) or, after tau_off, off (compression_update).
#include <cmath>

#include "sph/config.hpp"
#include "sph/particles.hpp"
#include "sph/switch_module.hpp"
#include "sph/viscosity.hpp"

namespace sph {
namespace {

void defaults(Config &c) {
  c.av_alpha_max = 1.5, c.av_alpha_initial = 0.0;
}

PetscErrorCode update(const SwitchStep &s) {
  PetscFunctionBeginUser;
  double *I, *M, *on, *toff;
  PetscCall(s.parts->get(field::comp_indicator, &I));
  PetscCall(s.parts->get(field::comp_mach, &M));
  PetscCall(s.parts->get(field::comp_state, &on));
  PetscCall(s.parts->get(field::comp_toff, &toff));
  for (int i = 0; i < s.n; ++i) {
    CompressionState st{on[i], toff[i]};
    s.alpha[i] =
        std::fmax(compression_update(*s.cfg, st, I[i], M[i], s.dt, s.c[i], s.H[i]), s.cfg->av_alpha_min);
    on[i] = st.on, toff[i] = st.off_time;
  }
  PetscCall(s.parts->restore(field::comp_toff, &toff));
  PetscCall(s.parts->restore(field::comp_state, &on));
  PetscCall(s.parts->restore(field::comp_mach, &M));
  PetscCall(s.parts->restore(field::comp_indicator, &I));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace

const SwitchModule switch_compression = {
    "compression",
    "compression-only switch with hysteresis (the seed talk; -av_directional, -av_torque_correction)",
    true,
    false,
    true,
    {{field::comp_indicator, 1, false, "CompressionIndicator"},
     {field::comp_mach, 1, false, nullptr},
     {field::comp_state, 1, true, nullptr},
     {field::comp_toff, 1, true, nullptr}},
    defaults,
    nullptr,
    update};

} // namespace sph
