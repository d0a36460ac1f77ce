#pragma once
// What every module registry shares (switches, conduction, gravity, formulations, viscosity forms):
// the option values of its modules, in registry order.
#include <string>
#include <vector>

namespace sph {

template <class M> std::vector<std::string> registry_names(const std::vector<const M *> &registry) {
  std::vector<std::string> n;
  for (const M *m : registry) n.push_back(m->name);
  return n;
}

} // namespace sph
