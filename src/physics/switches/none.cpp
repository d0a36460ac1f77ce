// No switch: every pair uses the constant -av_alpha.
#include "sph/switch_module.hpp"

namespace sph {

const SwitchModule switch_none = {"none", "constant alpha", false,   false,  false,
                                  {},     nullptr,          nullptr, nullptr};

} // namespace sph
