// Morris & Monaghan (1997) switch: alpha per particle as an ODE the integrator advances, with
// Rosswog's bounded source (METHODS §4.4; the rate is morris_monaghan_rate in viscosity.hpp).
#include "sph/config.hpp"
#include "sph/switch_module.hpp"
#include "sph/viscosity.hpp"

namespace sph {
namespace {

void defaults(Config &c) {
  c.av_alpha_min = 0.1, c.av_alpha_max = 1.5, c.av_decay = 0.1;
}

double rate(double alpha, double div, double c, double H, const Config &cfg) {
  return morris_monaghan_rate(alpha, div, c, H, cfg.av_alpha_min, cfg.av_alpha_max, cfg.av_decay);
}

} // namespace

const SwitchModule switch_morris_monaghan = {
    "morris_monaghan",
    "Morris & Monaghan (1997): d alpha/dt from -div v, decaying to alpha_min",
    true,
    false,
    false,
    {},
    defaults,
    rate,
    nullptr};

} // namespace sph
