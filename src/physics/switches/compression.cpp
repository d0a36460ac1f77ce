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

/// Its options: the directional (tensor) form and its torque correction, the indicator's floor and
/// the hysteresis thresholds of the indicator and the compression Mach number.
PetscErrorCode options(PetscOptionItems *PetscOptionsObject, MPI_Comm comm, Config &c) {
  PetscFunctionBeginUser;
  PetscCall(bool_option(PetscOptionsObject, "-av_directional",
                        "Compression switch: viscosity acts along the compression axes (tensor form)",
                        &c.av_directional));
  PetscCall(finite_real(PetscOptionsObject, comm, "-av_compression_epsilon",
                        "Compression switch: eps of the eps c/H floor", "", c.compression_epsilon,
                        &c.compression_epsilon));
  PetscCall(bool_option(PetscOptionsObject, "-av_torque_correction",
                        "Compression switch: project its directional pair force onto x_ij (central forces)",
                        &c.av_torque_correction));
  PetscCall(finite_real(PetscOptionsObject, comm, "-av_compression_on",
                        "Compression switch: indicator threshold to turn on", "", c.compression_on,
                        &c.compression_on));
  PetscCall(finite_real(PetscOptionsObject, comm, "-av_compression_off",
                        "Compression switch: indicator threshold to turn off", "", c.compression_off,
                        &c.compression_off));
  PetscCall(finite_real(PetscOptionsObject, comm, "-av_mach_on",
                        "Compression switch: compression Mach number to turn on", "", c.mach_on, &c.mach_on));
  PetscCall(finite_real(PetscOptionsObject, comm, "-av_mach_off",
                        "Compression switch: compression Mach number to turn off", "", c.mach_off, &c.mach_off));
  PetscCheck(c.compression_epsilon >= 0 && c.compression_on >= 0 && c.compression_off >= 0 && c.mach_on >= 0 &&
                 c.mach_off >= 0,
             comm, PETSC_ERR_USER,
             "-av_compression_epsilon/-av_compression_on/-av_compression_off/-av_mach_on/-av_mach_off: must be >= 0");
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
    update,
    options};

} // namespace sph
