#pragma once
// Branch-free selection for the pair loops. GCC vectorises a loop with AVX2 only when its
// conditionals become blends; it does not for `c ? a : b` whose value is then multiplied on, or with
// a division in one arm (it will not evaluate a division the source guards), and a pair loop with
// one such statement stays scalar (AVX-512's masks hide this). pick() chooses between two already
// computed values by their bits, so the loop vectorises, and it returns exactly a or b: results are
// the same as with the conditional. The unchosen value may be inf or NaN (a division by zero that
// the condition excludes): it is discarded, and floating-point exceptions are not trapped.
#include <cstdint>
#include <cstring>

namespace sph {

inline double pick(bool c, double a, double b) {
  std::uint64_t ia, ib;
  std::memcpy(&ia, &a, sizeof ia);
  std::memcpy(&ib, &b, sizeof ib);
  const std::uint64_t m = -static_cast<std::uint64_t>(c);
  const std::uint64_t r = (ia & m) | (ib & ~m);
  double d;
  std::memcpy(&d, &r, sizeof d);
  return d;
}
/// max(x, 0) and min(x, 0), as x > 0 ? x : 0 and x < 0 ? x : 0.
inline double max0(double x) {
  return pick(x > 0.0, x, 0.0);
}
inline double min0(double x) {
  return pick(x < 0.0, x, 0.0);
}

} // namespace sph
