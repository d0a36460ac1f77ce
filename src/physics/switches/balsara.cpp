// Balsara (1995) switch: the constant alpha times f = |div v| / (|div v| + |curl v| + eps c/h), computed
// in the hydro's force pass (METHODS §4.3); no state of its own.
#include "sph/switch_module.hpp"

namespace sph {

const SwitchModule switch_balsara = {"balsara", "constant alpha times the Balsara (1995) shear limiter",
                                     false,     true,
                                     false,     {},
                                     nullptr,   nullptr,
                                     nullptr};

} // namespace sph
