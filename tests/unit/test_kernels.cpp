// Kernel properties (METHODS §1.2): normalisation by quadrature in each dimension, the
// Dehnen-Aly gamma_K from the second moment, compact support, monotonicity and derivatives.
#include <gtest/gtest.h>

#include <cmath>

#include "sph/kernel.hpp"

using namespace sph;

namespace {

// Composite 8-point Gauss-Legendre on [a, b] with n panels.
template <class F> double integrate(F &&f, double a, double b, int n) {
  static const double x[4] = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267, 0.9602898564975363};
  static const double w[4] = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745, 0.1012285362903763};
  double s = 0, h = (b - a) / n;
  for (int p = 0; p < n; ++p) {
    const double c = a + (p + 0.5) * h, r = 0.5 * h;
    for (int k = 0; k < 4; ++k) s += w[k] * r * (f(c - r * x[k]) + f(c + r * x[k]));
  }
  return s;
}

// Integral over [0,1] in q split at the spline knots (1/3, 1/2, 2/3) so each panel is polynomial.
template <class F> double integrate_q(F &&f) {
  const double knots[] = {0.0, 1.0 / 3.0, 0.5, 2.0 / 3.0, 1.0};
  double s = 0;
  for (int k = 0; k < 4; ++k) s += integrate(f, knots[k], knots[k + 1], 8);
  return s;
}

template <class K, int D> void check_kernel(double gamma_expected) {
  // Surface factor of the unit sphere in D dimensions, W dV = C w(q) * S_D q^(D-1) dq for H = 1.
  const double S = D == 1 ? 2.0 : D == 2 ? 2.0 * kPi : 4.0 * kPi;
  const double norm = integrate_q([](double q) { return K::C * K::w(q) * std::pow(q, D - 1); }) * S;
  EXPECT_NEAR(norm, 1.0, 1e-10) << "normalisation, d = " << D;
  // Second moment: sigma^2 = (1/d) int r^2 W dV; Dehnen & Aly: h = 2 sigma, gamma_K = H / h.
  const double m2 = integrate_q([](double q) { return K::C * K::w(q) * std::pow(q, D + 1); }) * S / D;
  EXPECT_NEAR(1.0 / (2.0 * std::sqrt(m2)), gamma_expected, 2e-6) << "gamma_K, d = " << D;
  EXPECT_NEAR(1.0 / (2.0 * std::sqrt(m2)), K::gamma_K, 2e-6);
  // Support, sign of the derivative, continuity, derivative against finite differences.
  EXPECT_EQ(K::w(1.0), 0.0);
  EXPECT_EQ(K::w(1.3), 0.0);
  EXPECT_EQ(K::dw(1.0), 0.0);
  EXPECT_NEAR(K::w(0.0), K::w0, 1e-15);
  for (double q = 1e-3; q < 1.0; q += 1e-3) {
    EXPECT_LE(K::dw(q), 1e-15) << "q = " << q;
    const double e = 1e-6;
    const double fd = (K::w(q + e) - K::w(q - e)) / (2 * e);
    EXPECT_NEAR(K::dw(q), fd, 1e-7 * (1.0 + std::fabs(fd))) << "q = " << q;
  }
  for (double knot : {1.0 / 3.0, 0.5, 2.0 / 3.0}) {
    EXPECT_NEAR(K::w(knot - 1e-12), K::w(knot + 1e-12), 1e-10);
    EXPECT_NEAR(K::dw(knot - 1e-12), K::dw(knot + 1e-12), 1e-9);
  }
}

} // namespace

TEST(Kernels, CubicSplineM4) {
  check_kernel<Kernel<KernelType::M4, 1>, 1>(1.732051);
  check_kernel<Kernel<KernelType::M4, 2>, 2>(1.778002);
  check_kernel<Kernel<KernelType::M4, 3>, 3>(1.825742);
}

TEST(Kernels, QuinticM6) {
  check_kernel<Kernel<KernelType::M6, 1>, 1>(2.121321);
  check_kernel<Kernel<KernelType::M6, 2>, 2>(2.158131);
  check_kernel<Kernel<KernelType::M6, 3>, 3>(2.195775);
}

TEST(Kernels, WendlandC2) {
  check_kernel<Kernel<KernelType::WendlandC2, 1>, 1>(1.620185);
  check_kernel<Kernel<KernelType::WendlandC2, 2>, 2>(1.897367);
  check_kernel<Kernel<KernelType::WendlandC2, 3>, 3>(1.936492);
}

TEST(Kernels, WendlandC4) {
  check_kernel<Kernel<KernelType::WendlandC4, 1>, 1>(1.936492);
  check_kernel<Kernel<KernelType::WendlandC4, 2>, 2>(2.171239);
  check_kernel<Kernel<KernelType::WendlandC4, 3>, 3>(2.207940);
}

TEST(Kernels, WendlandC6) {
  check_kernel<Kernel<KernelType::WendlandC6, 1>, 1>(2.207940);
  check_kernel<Kernel<KernelType::WendlandC6, 2>, 2>(2.415230);
  check_kernel<Kernel<KernelType::WendlandC6, 3>, 3>(2.449490);
}

TEST(Kernels, TargetNeighbourNumber) {
  // SWIFT's default eta = 1.2348 with M4 in 3-D gives about 48 neighbours (METHODS §1.3).
  EXPECT_NEAR(target_neighbours(KernelType::M4, 3, 1.2348), 48.0, 0.2);
}
