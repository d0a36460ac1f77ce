// Viscosity switches on synthetic velocity fields (issue 4, acceptance 6): the compression switch
// stays off in pure shear, rigid rotation and isotropic compression, turns on in planar compression
// and its hysteresis keeps it on for tau_off after the compression stops; the matrix-corrected
// gradient of the hydro's gradient pass is exact for linear velocity fields.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "sph/domain.hpp"
#include "sph/hydro.hpp"
#include "sph/scene.hpp"
#include "sph/viscosity.hpp"

using namespace sph;

namespace {

Config switch_config(int d) {
  Config cfg;
  cfg.dim = d;
  cfg.av_switch = AVSwitch::Compression;
  cfg.av_alpha_max = 1.5;
  cfg.av_decay = 0.05;
  return cfg;
}

CompressionIndicator indicator(int d, std::vector<double> G) {
  return compression_indicator(d, G.data(), 1.0, 0.05, 0.01);
}

} // namespace

TEST(Switches, EigenDecomposition) {
  const double A[9] = {2, 1, 0.5, 1, -3, 0.2, 0.5, 0.2, 1};
  double l[3], n[3];
  symmetric_eigen(3, A, l, n);
  EXPECT_LE(l[0], l[1]);
  EXPECT_LE(l[1], l[2]);
  EXPECT_NEAR(l[0] + l[1] + l[2], 0.0, 1e-12); // trace
  double An[3] = {0, 0, 0};
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) An[a] += A[3 * a + b] * n[b];
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(An[a], l[0] * n[a], 1e-12);
}

TEST(Switches, CompressionIndicatorOnSyntheticFields) {
  const Config cfg = switch_config(3);
  const double S = 1000.0; // so that the eps c / H floor (0.2 here) is negligible
  // pure shear v_x = S y: eigenvalues +-S/2 and 0, omega = S -> I = 0.5 (off)
  EXPECT_NEAR(indicator(3, {0, S, 0, 0, 0, 0, 0, 0, 0}).indicator, 0.5, 1e-3);
  EXPECT_NEAR(indicator(2, {0, S, 0, 0}).indicator, 0.5, 1e-3);
  // rigid rotation: the strain rate vanishes -> I = 0
  EXPECT_NEAR(indicator(3, {0, -S, 0, S, 0, 0, 0, 0, 0}).indicator, 0.0, 1e-12);
  // isotropic compression: I = 1/2 in 3-D, 1 in 2-D (below theta_on = 2)
  EXPECT_NEAR(indicator(3, {-S, 0, 0, 0, -S, 0, 0, 0, -S}).indicator, 0.5, 1e-3);
  EXPECT_NEAR(indicator(2, {-S, 0, 0, -S}).indicator, 1.0, 1e-3);
  // planar compression along x: one eigenvalue -> large indicator, compression axis along x
  const CompressionIndicator planar = indicator(3, {-S, 0, 0, 0, 0, 0, 0, 0, 0});
  EXPECT_GT(planar.indicator, cfg.compression_on);
  EXPECT_GT(planar.mach, cfg.mach_on);
  EXPECT_NEAR(std::fabs(planar.n1[0]), 1.0, 1e-12);
  for (const auto &G : {std::vector<double>{0, S, 0, 0, 0, 0, 0, 0, 0}, {0, -S, 0, S, 0, 0, 0, 0, 0},
                        {-S, 0, 0, 0, -S, 0, 0, 0, -S}}) {
    CompressionState st;
    const CompressionIndicator ci = indicator(3, G);
    for (int k = 0; k < 100; ++k) EXPECT_EQ(compression_update(cfg, st, ci.indicator, ci.mach, 1e-3, 1.0, 0.05), 0.0);
  }
}

TEST(Switches, CompressionHysteresis) {
  const Config cfg = switch_config(3);
  const double c = 1.0, H = 0.05, dt = 1e-3, tau_off = H / (cfg.av_decay * c); // 1.0
  CompressionState st;
  const CompressionIndicator on = indicator(3, {-10, 0, 0, 0, 0, 0, 0, 0, 0});
  EXPECT_EQ(compression_update(cfg, st, on.indicator, on.mach, dt, c, H), cfg.av_alpha_max);
  // The compression stops: the switch stays on for tau_off, then turns off.
  double t = 0;
  const CompressionIndicator none = indicator(3, {0, 0, 0, 0, 0, 0, 0, 0, 0});
  while (t < tau_off - 2 * dt) {
    EXPECT_EQ(compression_update(cfg, st, none.indicator, none.mach, dt, c, H), cfg.av_alpha_max) << "t = " << t;
    t += dt;
  }
  for (int k = 0; k < 5; ++k) compression_update(cfg, st, none.indicator, none.mach, dt, c, H);
  EXPECT_EQ(compression_update(cfg, st, none.indicator, none.mach, dt, c, H), 0.0);
  // A short pause shorter than tau_off does not turn it off.
  compression_update(cfg, st, on.indicator, on.mach, dt, c, H);
  for (int k = 0; k < 100; ++k) compression_update(cfg, st, none.indicator, none.mach, dt, c, H);
  EXPECT_EQ(compression_update(cfg, st, on.indicator, on.mach, dt, c, H), cfg.av_alpha_max);
}

namespace {

// A linear velocity field v = G x on perturbed particles between open boundaries (no ghosts): the
// matrix-corrected gradient of the gradient pass reproduces G for every particle.
template <int D> void check_linear_gradient() {
  MPI_Comm comm = PETSC_COMM_WORLD;
  int rank;
  MPI_Comm_rank(comm, &rank);
  Config cfg;
  cfg.dim = D;
  cfg.kernel = KernelType::WendlandC4;
  cfg.eta = 1.3;
  cfg.av_switch = AVSwitch::CullenDehnen;
  cfg.h_tolerance = 1e-10;
  Box box;
  for (int a = 0; a < 3; ++a) box.boundary[a] = Box::Boundary::Open;
  const int n1 = D == 1 ? 100 : D == 2 ? 16 : 12;
  const double G[9] = {0.3, -1.2, 0.7, 2.1, -0.4, 0.9, -0.6, 1.5, 0.2};
  std::vector<double> x, v, m, u, H, ap;
  const double dx = 1.0 / n1;
  long total = 1;
  for (int a = 0; a < D; ++a) total *= n1;
  Domain dom;
  const double Hg = 2.0 * cfg.eta * dx;
  // Particles at the free edges would grow their support past a decomposed subdomain: cap it (the
  // estimator stays exact for linear fields with any neighbour set that spans the space).
  cfg.h_max = 1.25 * Hg;
  ASSERT_EQ(dom.create(comm, box, D, Hg, 1.1 * Hg), 0);
  for (long p = 0; p < total; ++p) {
    double y[3] = {0, 0, 0};
    long q = p;
    for (int a = 0; a < D; ++a, q /= n1) y[a] = (q % n1 + 0.5 + 0.4 * (hash_uniform(p, a) - 0.5)) * dx;
    if (dom.owner(y) != rank) continue;
    for (int a = 0; a < D; ++a) {
      x.push_back(y[a]);
      double va = 0;
      for (int b = 0; b < D; ++b) va += G[3 * a + b] * y[b];
      v.push_back(va);
      ap.push_back(0.0);
    }
    m.push_back(std::pow(dx, D)), u.push_back(1.0), H.push_back(Hg);
  }
  const int n = static_cast<int>(m.size());
  std::vector<double> acc(D * n), du(n), gv(D * D * n), aloc(n), vcd(n), alpha(n, 1.0);
  Hydro<D> hydro(cfg, box, dom);
  hydro.set_r_cut(1.1 * Hg);
  HydroState in;
  in.n = n, in.x = x.data(), in.v = v.data(), in.u = u.data(), in.m = m.data(), in.H = H.data();
  in.alpha = alpha.data(), in.accel_prev = ap.data();
  HydroOutput out;
  out.accel = acc.data(), out.dudt = du.data(), out.grad_v = gv.data(), out.alpha_loc = aloc.data();
  out.vsig_cd = vcd.data();
  ASSERT_EQ(hydro.evaluate(in, out), 0);
  double err = 0, scale = 0;
  for (int i = 0; i < n; ++i)
    for (int a = 0; a < D; ++a)
      for (int b = 0; b < D; ++b) {
        err = std::max(err, std::fabs(gv[D * D * i + D * a + b] - G[3 * a + b]));
        scale = std::max(scale, std::fabs(G[3 * a + b]));
      }
  EXPECT_LT(err / scale, 1e-12) << "matrix-corrected gradient of a linear field, d = " << D;
}

} // namespace

TEST(Switches, MatrixCorrectedGradientExactForLinearFields) {
  check_linear_gradient<1>();
  check_linear_gradient<2>();
  check_linear_gradient<3>();
}
