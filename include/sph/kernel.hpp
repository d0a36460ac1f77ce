#pragma once
// SPH kernels in the support-radius convention of METHODS §1.1:
//   W(r, H) = C_d / H^d * w(q),  q = r / H in [0, 1],  w(q) = 0 for q >= 1.
// H is the compact-support radius; the resolution length in the Dehnen & Aly (2012) convention is
// h = H / gamma_K, and the target neighbour number inside H is N_H = V_d (gamma_K eta)^d.
#include <cmath>
#include <string>

#include "sph/branchless.hpp"

namespace sph {

enum class KernelType { M4, M6, WendlandC2, WendlandC4, WendlandC6 };

inline constexpr double kPi = 3.14159265358979323846;

// Pure polynomial pieces; every kernel struct provides w(q), dw(q) = dw/dq for 0 <= q, and its
// normalisation C and gamma_K = H/h for its dimension (METHODS §1.2, re-checked by tests/kernels).
template <KernelType K, int D> struct Kernel;

namespace detail {
inline double pos(double x) { return max0(x); } // branch-free (branchless.hpp)
inline double p2(double x) { return x * x; }
inline double p3(double x) { return x * x * x; }
inline double p4(double x) { return p2(p2(x)); }
} // namespace detail

template <int D> struct Kernel<KernelType::M4, D> {
  static constexpr double C = D == 1 ? 8.0 / 3.0 : D == 2 ? 80.0 / (7.0 * kPi) : 16.0 / kPi;
  static constexpr double gamma_K = D == 1 ? 1.732051 : D == 2 ? 1.778002 : 1.825742;
  static constexpr double w0 = 0.5;
  static inline double w(double q) {
    using namespace detail;
    const double a = pos(1.0 - q), b = pos(0.5 - q);
    return p3(a) - 4.0 * p3(b);
  }
  static inline double dw(double q) {
    using namespace detail;
    const double a = pos(1.0 - q), b = pos(0.5 - q);
    return -3.0 * a * a + 12.0 * b * b;
  }
};

template <int D> struct Kernel<KernelType::M6, D> {
  static constexpr double C =
      D == 1 ? 243.0 / 40.0 : D == 2 ? 15309.0 / (478.0 * kPi) : 2187.0 / (40.0 * kPi);
  static constexpr double gamma_K = D == 1 ? 2.121321 : D == 2 ? 2.158131 : 2.195775;
  static constexpr double w0 = 1.0 - 6.0 * 32.0 / 243.0 + 15.0 / 243.0;
  static inline double w(double q) {
    using namespace detail;
    const double a = pos(1.0 - q), b = pos(2.0 / 3.0 - q), c = pos(1.0 / 3.0 - q);
    return p4(a) * a - 6.0 * p4(b) * b + 15.0 * p4(c) * c;
  }
  static inline double dw(double q) {
    using namespace detail;
    const double a = pos(1.0 - q), b = pos(2.0 / 3.0 - q), c = pos(1.0 / 3.0 - q);
    return -5.0 * p4(a) + 30.0 * p4(b) - 75.0 * p4(c);
  }
};

// Wendland functions: 1-D uses psi_{1,k}, 2-D and 3-D use psi_{3,k} (METHODS §1.2 note).
template <int D> struct Kernel<KernelType::WendlandC2, D> {
  static constexpr double C = D == 1 ? 5.0 / 4.0 : D == 2 ? 7.0 / kPi : 21.0 / (2.0 * kPi);
  static constexpr double gamma_K = D == 1 ? 1.620185 : D == 2 ? 1.897367 : 1.936492;
  static constexpr double w0 = 1.0;
  static inline double w(double q) {
    using namespace detail;
    const double a = pos(1.0 - q);
    if constexpr (D == 1) return p3(a) * (1.0 + 3.0 * q);
    else return p4(a) * (1.0 + 4.0 * q);
  }
  static inline double dw(double q) {
    using namespace detail;
    const double a = pos(1.0 - q);
    if constexpr (D == 1) return -12.0 * q * a * a;
    else return -20.0 * q * p3(a);
  }
};

template <int D> struct Kernel<KernelType::WendlandC4, D> {
  static constexpr double C = D == 1 ? 3.0 / 2.0 : D == 2 ? 9.0 / kPi : 495.0 / (32.0 * kPi);
  static constexpr double gamma_K = D == 1 ? 1.936492 : D == 2 ? 2.171239 : 2.207940;
  static constexpr double w0 = 1.0;
  static inline double w(double q) {
    using namespace detail;
    const double a = pos(1.0 - q);
    if constexpr (D == 1) return p4(a) * a * (1.0 + 5.0 * q + 8.0 * q * q);
    else return p4(a) * p2(a) * (1.0 + 6.0 * q + (35.0 / 3.0) * q * q);
  }
  static inline double dw(double q) {
    using namespace detail;
    const double a = pos(1.0 - q);
    if constexpr (D == 1) return -14.0 * q * p4(a) * (1.0 + 4.0 * q);
    else return -(56.0 / 3.0) * q * p4(a) * a * (1.0 + 5.0 * q);
  }
};

template <int D> struct Kernel<KernelType::WendlandC6, D> {
  static constexpr double C = D == 1 ? 55.0 / 32.0 : D == 2 ? 78.0 / (7.0 * kPi) : 1365.0 / (64.0 * kPi);
  static constexpr double gamma_K = D == 1 ? 2.207940 : D == 2 ? 2.415230 : 2.449490;
  static constexpr double w0 = 1.0;
  static inline double w(double q) {
    using namespace detail;
    const double a = pos(1.0 - q);
    if constexpr (D == 1) return p4(a) * p3(a) * (1.0 + 7.0 * q + 19.0 * q * q + 21.0 * q * q * q);
    else return p4(p2(a)) * (1.0 + 8.0 * q + 25.0 * q * q + 32.0 * q * q * q);
  }
  static inline double dw(double q) {
    using namespace detail;
    const double a = pos(1.0 - q);
    if constexpr (D == 1) return -6.0 * q * p4(a) * p2(a) * (3.0 + 18.0 * q + 35.0 * q * q);
    else return -22.0 * q * p4(a) * p3(a) * (1.0 + 7.0 * q + 16.0 * q * q);
  }
};

/// Run-time description of a kernel (names, gamma_K) for options, banner and tests.
struct KernelInfo {
  KernelType type;
  const char *name;
  double gamma_K[3]; // for d = 1, 2, 3
};

/// All kernels with their option names, in the order -help lists them.
inline const KernelInfo *kernel_table(int *count) {
  static const KernelInfo table[] = {
      {KernelType::M4, "m4", {Kernel<KernelType::M4, 1>::gamma_K, Kernel<KernelType::M4, 2>::gamma_K,
                              Kernel<KernelType::M4, 3>::gamma_K}},
      {KernelType::M6, "m6", {Kernel<KernelType::M6, 1>::gamma_K, Kernel<KernelType::M6, 2>::gamma_K,
                              Kernel<KernelType::M6, 3>::gamma_K}},
      {KernelType::WendlandC2, "wendland_c2",
       {Kernel<KernelType::WendlandC2, 1>::gamma_K, Kernel<KernelType::WendlandC2, 2>::gamma_K,
        Kernel<KernelType::WendlandC2, 3>::gamma_K}},
      {KernelType::WendlandC4, "wendland_c4",
       {Kernel<KernelType::WendlandC4, 1>::gamma_K, Kernel<KernelType::WendlandC4, 2>::gamma_K,
        Kernel<KernelType::WendlandC4, 3>::gamma_K}},
      {KernelType::WendlandC6, "wendland_c6",
       {Kernel<KernelType::WendlandC6, 1>::gamma_K, Kernel<KernelType::WendlandC6, 2>::gamma_K,
        Kernel<KernelType::WendlandC6, 3>::gamma_K}},
  };
  *count = 5;
  return table;
}

inline const KernelInfo &kernel_info(KernelType t) {
  int n;
  const KernelInfo *tab = kernel_table(&n);
  return tab[static_cast<int>(t)];
}

/// Unit-ball volume V_d.
inline double unit_ball_volume(int d) { return d == 1 ? 2.0 : d == 2 ? kPi : 4.0 * kPi / 3.0; }

/// Target neighbour number inside the support for resolution eta (METHODS §1.3).
inline double target_neighbours(KernelType t, int d, double eta) {
  return unit_ball_volume(d) * std::pow(kernel_info(t).gamma_K[d - 1] * eta, d);
}

/// Carries a kernel type through a generic lambda: dispatch_kernel<D>(t, [&](auto tag) {
///   using K = typename decltype(tag)::type; ... }).
template <class K> struct KernelTag {
  using type = K;
};

/// Calls f(KernelTag<K>{}) with the compile-time kernel matching t.
template <int D, class F> decltype(auto) dispatch_kernel(KernelType t, F &&f) {
  switch (t) {
  case KernelType::M4: return f(KernelTag<Kernel<KernelType::M4, D>>{});
  case KernelType::M6: return f(KernelTag<Kernel<KernelType::M6, D>>{});
  case KernelType::WendlandC2: return f(KernelTag<Kernel<KernelType::WendlandC2, D>>{});
  case KernelType::WendlandC4: return f(KernelTag<Kernel<KernelType::WendlandC4, D>>{});
  default: return f(KernelTag<Kernel<KernelType::WendlandC6, D>>{});
  }
}

} // namespace sph
