// Angular momentum of one force evaluation with the directional (compression-axis) viscosity
// (issue 4, METHODS §4.9 ii): for an isolated cloud of particles (open boundaries, so that total
// angular momentum is a conserved quantity), the torque sum_i m_i x_i x a_i vanishes to round-off
// with -av_torque_correction and not without it; momentum and energy are conserved in both cases.
// Runs on any number of ranks (sums are global).
#include <gtest/gtest.h>
#include <mpi.h>

#include <cmath>
#include <vector>

#include "sph/domain.hpp"
#include "sph/hydro.hpp"
#include "sph/scene.hpp"

using namespace sph;

namespace {

struct Balance {
  double momentum, torque, energy;
};

template <int D> Balance torque_balance(bool correction) {
  MPI_Comm comm = PETSC_COMM_WORLD;
  int rank;
  MPI_Comm_rank(comm, &rank);
  Config cfg;
  cfg.dim = D;
  cfg.kernel = KernelType::WendlandC4;
  cfg.eta = 1.4;
  cfg.h_tolerance = 1e-11;
  cfg.gamma = 5.0 / 3.0;
  cfg.av_type = AVType::Monaghan97;
  cfg.av_switch = AVSwitch::Compression;
  cfg.av_directional = true;
  cfg.av_torque_correction = correction;
  Box box;
  for (int a = 0; a < 3; ++a) box.boundary[a] = Box::Boundary::Open;

  // A perturbed lattice ball of radius 0.3 around the box centre, compressed along x and rotating,
  // with random velocity noise: compression axes differ from the pair directions.
  const int n1 = D == 2 ? 40 : 16;
  const double dx = 0.6 / n1;
  std::vector<double> X, V, M, U, Hg, AL;
  for (int k = 0; k < (D == 3 ? n1 : 1); ++k)
    for (int j = 0; j < n1; ++j)
      for (int i = 0; i < n1; ++i) {
        const int p = static_cast<int>(M.size()), c[3] = {i, j, k};
        double x[3] = {0.5, 0.5, 0.5}, r2 = 0;
        for (int a = 0; a < D; ++a) {
          x[a] = 0.2 + (c[a] + 0.5 + 0.4 * (hash_uniform(p, 1 + a) - 0.5)) * dx;
          r2 += (x[a] - 0.5) * (x[a] - 0.5);
        }
        if (r2 > 0.09) continue;
        double v[3] = {-2.0 * (x[0] - 0.5), 0.7 * (x[0] - 0.5) - 0.3 * (x[1] - 0.5), 0.4 * (x[1] - 0.5)};
        v[0] -= 0.7 * (x[1] - 0.5);
        for (int a = 0; a < 3; ++a) {
          X.push_back(x[a]);
          V.push_back(a < D ? v[a] + 0.2 * (hash_uniform(p, 5 + a) - 0.5) : 0.0);
        }
        M.push_back(std::pow(dx, D) * (1.0 + 0.3 * (hash_uniform(p, 9) - 0.5)));
        U.push_back(1.0 + 0.5 * hash_uniform(p, 10));
        Hg.push_back(2.0 * cfg.eta * dx);
        AL.push_back(0.3 + hash_uniform(p, 12));
      }
  const int N = static_cast<int>(M.size());
  double hmax = 0;
  for (double h : Hg) hmax = std::max(hmax, h);
  Domain dom;
  EXPECT_EQ(dom.create(comm, box, D, 1.5 * hmax, 1.6 * hmax), 0);
  std::vector<int> mine;
  for (int p = 0; p < N; ++p)
    if (dom.owner(&X[3 * p]) == rank) mine.push_back(p);
  const int n = static_cast<int>(mine.size());
  std::vector<double> x(D * n), v(D * n), m(n), u(n), H(n), al(n), ap(D * n, 0.0), acc(D * n), du(n), gv(D * D * n);
  for (int k = 0; k < n; ++k) {
    const int p = mine[k];
    for (int a = 0; a < D; ++a) x[D * k + a] = X[3 * p + a], v[D * k + a] = V[3 * p + a];
    m[k] = M[p], u[k] = U[p], H[k] = Hg[p], al[k] = AL[p];
  }
  Hydro<D> hydro(cfg, box, dom);
  hydro.set_r_cut(1.6 * hmax);
  HydroState in;
  in.n = n, in.x = x.data(), in.v = v.data(), in.u = u.data(), in.m = m.data(), in.H = H.data(), in.alpha = al.data();
  in.accel_prev = ap.data();
  HydroOutput out;
  out.accel = acc.data(), out.dudt = du.data(), out.grad_v = gv.data();
  EXPECT_EQ(hydro.evaluate(in, out), 0);

  // Global sums: momentum, torque about the box centre, energy rate, and their scales.
  double s[8] = {0, 0, 0, 0, 0, 0, 0, 0}; // momentum rate [3], torque [3], energy rate
  double L[3] = {0, 0, 0}, scaleP = 0, scaleL = 0, dE = 0, scaleE = 0;
  for (int k = 0; k < n; ++k) {
    double xc[3] = {0, 0, 0}, a3[3] = {0, 0, 0}, va = 0;
    for (int a = 0; a < D; ++a) {
      xc[a] = x[D * k + a] - 0.5, a3[a] = acc[D * k + a];
      s[a] += m[k] * a3[a], scaleP += m[k] * std::fabs(a3[a]);
      va += v[D * k + a] * a3[a];
    }
    L[0] += m[k] * (xc[1] * a3[2] - xc[2] * a3[1]);
    L[1] += m[k] * (xc[2] * a3[0] - xc[0] * a3[2]);
    L[2] += m[k] * (xc[0] * a3[1] - xc[1] * a3[0]);
    scaleL += m[k] * std::sqrt(xc[0] * xc[0] + xc[1] * xc[1] + xc[2] * xc[2]) *
              std::sqrt(a3[0] * a3[0] + a3[1] * a3[1] + a3[2] * a3[2]);
    dE += m[k] * (va + du[k]), scaleE += m[k] * (std::fabs(va) + std::fabs(du[k]));
  }
  for (int a = 0; a < 3; ++a) s[3 + a] = L[a];
  s[6] = dE;
  double sc[3] = {scaleP, scaleL, scaleE}, g[8], gs[3];
  MPI_Allreduce(s, g, 8, MPI_DOUBLE, MPI_SUM, comm);
  MPI_Allreduce(sc, gs, 3, MPI_DOUBLE, MPI_SUM, comm);
  Balance b;
  b.momentum = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]) / gs[0];
  b.torque = std::sqrt(g[3] * g[3] + g[4] * g[4] + g[5] * g[5]) / gs[1];
  b.energy = std::fabs(g[6]) / gs[2];
  return b;
}

template <int D> void check_torque() {
  const Balance on = torque_balance<D>(true), off = torque_balance<D>(false);
  EXPECT_LT(on.momentum, 1e-13);
  EXPECT_LT(off.momentum, 1e-13);
  EXPECT_LT(on.energy, 1e-13);
  EXPECT_LT(off.energy, 1e-13);
  EXPECT_LT(on.torque, 1e-13) << "torque-corrected directional viscosity exerts a net torque";
  // The scale includes the (central) pressure forces, so the transverse viscous torque is a small
  // but clearly non-round-off fraction of it (measured 4e-6 in 2-D, 3e-5 in 3-D).
  EXPECT_GT(off.torque, 1e-7) << "the uncorrected directional viscosity should exert a net torque here";
  ::testing::Test::RecordProperty("torque_on", std::to_string(on.torque));
  ::testing::Test::RecordProperty("torque_off", std::to_string(off.torque));
}

} // namespace

TEST(Torque, DirectionalViscosity2D) { check_torque<2>(); }
TEST(Torque, DirectionalViscosity3D) { check_torque<3>(); }
