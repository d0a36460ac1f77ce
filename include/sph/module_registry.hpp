#pragma once
// What every module registry shares (switches, conduction, gravity, formulations, viscosity forms):
// the option values of its modules in registry order, and the option's help text listing them.
#include <string>
#include <vector>

namespace sph {

template <class M> std::vector<std::string> registry_names(const std::vector<const M *> &registry) {
  std::vector<std::string> n;
  for (const M *m : registry) n.push_back(m->name);
  return n;
}

/// An option's help text: the title, then each module's name and one-phrase help.
template <class M> std::string registry_help(const char *title, const std::vector<const M *> &registry) {
  std::string h = title;
  for (const M *m : registry) h += std::string("; ") + m->name + ": " + m->help;
  return h;
}

} // namespace sph
