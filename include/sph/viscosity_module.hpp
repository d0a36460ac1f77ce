#pragma once
// Artificial viscosity forms as modules (docs/methods.md, -av_type). A form is one file in
// src/physics/viscosity_forms/ filling one ViscosityModule (its name and help, its default beta,
// whether it needs the gradient pass, whether it is a pair term the midpoint reconstruction can
// use) plus its line in viscosity_forms.def. The pair terms themselves are functions of
// src/physics/pair_dissipation.hpp that the force pass chooses at compile time; the switches that
// scale alpha are modules of their own (switch_module.hpp).
#include <string>
#include <vector>

#include "sph/module_registry.hpp"

namespace sph {

enum class AVType {
#define SPH_VISCOSITY(E, id) E,
#include "sph/viscosity_forms.def"
#undef SPH_VISCOSITY
};

struct ViscosityModule {
  const char *name;             // the -av_type value
  const char *help;             // one phrase: what it is and its source
  double (*beta)(double alpha); // the default -av_beta for a given -av_alpha
  bool gradients;               // needs the gradient pass (the matrix-corrected div v)
  bool pairwise;                // a pair term (-av_reconstruct applies)
};

#define SPH_VISCOSITY(E, id) extern const ViscosityModule viscosity_##id;
#include "sph/viscosity_forms.def"
#undef SPH_VISCOSITY

/// Every form in viscosity_forms.def order (the AVType values index it).
const std::vector<const ViscosityModule *> &viscosity_registry();
inline const ViscosityModule &viscosity_module(AVType t) { return *viscosity_registry()[static_cast<int>(t)]; }
/// The -av_type names, in registry order.
inline std::vector<std::string> viscosity_names() { return registry_names(viscosity_registry()); }

} // namespace sph
