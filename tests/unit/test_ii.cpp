// The Imaeda-Inutsuka smoothing operator and solve (issue 6, acceptance 1; METHODS §5.2, §5.4) on a
// disordered periodic 2-D and 3-D cloud, on any number of ranks:
// - S applied to a constant reproduces it (rows of S sum to one) to 1e-12;
// - S^T is the adjoint of S, the normal operator is symmetric (global inner products);
// - the assembled MPIAIJ S applies exactly like the matrix-free shell;
// - a uniform flow is a fixed point: from a perturbed guess the solve returns V = u to the tolerance.
#include <gtest/gtest.h>
#include <mpi.h>
#include <petscksp.h>

#include <cmath>
#include <vector>

#include "sph/domain.hpp"
#include "sph/hydro.hpp"
#include "sph/ii.hpp"
#include "sph/scene.hpp"

using namespace sph;

namespace {

double gdot(const std::vector<double> &a, const std::vector<double> &b) {
  double s = 0, g;
  for (size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  MPI_Allreduce(&s, &g, 1, MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
  return g;
}

double gmax(double x) {
  double g;
  MPI_Allreduce(&x, &g, 1, MPI_DOUBLE, MPI_MAX, PETSC_COMM_WORLD);
  return g;
}

template <int D> void check_ii(KernelType kernel) {
  MPI_Comm comm = PETSC_COMM_WORLD;
  int rank;
  MPI_Comm_rank(comm, &rank);
  Config cfg;
  cfg.dim = D;
  cfg.kernel = kernel;
  cfg.eta = D == 2 ? 1.6 : 1.3;
  cfg.h_tolerance = 1e-10;
  cfg.ii = true;
  cfg.ii_lambda = 1e-2;
  Box box; // periodic unit box
  const int n1 = D == 2 ? 24 : 20;
  const double dx = 1.0 / n1;
  std::vector<double> X, M, Hg;
  for (int k = 0; k < (D == 3 ? n1 : 1); ++k)
    for (int j = 0; j < n1; ++j)
      for (int i = 0; i < n1; ++i) {
        const int p = static_cast<int>(M.size()), c[3] = {i, j, k};
        for (int a = 0; a < 3; ++a)
          X.push_back(a < D ? (c[a] + 0.5 + 0.6 * (hash_uniform(p, 1 + a) - 0.5)) * dx : 0.0);
        M.push_back(std::pow(dx, D) * (1.0 + 0.4 * (hash_uniform(p, 9) - 0.5)));
        Hg.push_back(support_guess(cfg, dx));
      }
  double hmax = 0;
  for (double h : Hg) hmax = std::max(hmax, h);
  Domain dom;
  ASSERT_EQ(dom.create(comm, box, D, 1.5 * hmax, 1.6 * hmax), 0);
  std::vector<int> mine;
  for (int p = 0; p < static_cast<int>(M.size()); ++p)
    if (dom.owner(&X[3 * p]) == rank) mine.push_back(p);
  const int n = static_cast<int>(mine.size());
  std::vector<double> x(D * n), v(D * n, 0.0), m(n), u(n, 1.0), H(n), acc(D * n), du(n);
  std::vector<std::int64_t> ids(n);
  for (int k = 0; k < n; ++k) {
    const int p = mine[k];
    for (int a = 0; a < D; ++a) x[D * k + a] = X[3 * p + a];
    m[k] = M[p], H[k] = Hg[p], ids[k] = p;
  }
  Hydro<D> hydro(cfg, box, dom);
  hydro.set_r_cut(1.6 * hmax);
  HydroState in;
  in.n = n, in.x = x.data(), in.v = v.data(), in.u = u.data(), in.m = m.data(), in.H = H.data();
  HydroOutput out;
  out.accel = acc.data(), out.dudt = du.data();
  ASSERT_EQ(hydro.evaluate(in, out), 0); // converged support radii

  IISolver<D> ii(comm, cfg, hydro);
  ASSERT_EQ(PetscOptionsSetValue(nullptr, "-ii_ksp_rtol", "1e-11"), 0);
  ASSERT_EQ(ii.create(), 0);
  ASSERT_EQ(PetscOptionsClearValue(nullptr, "-ii_ksp_rtol"), 0);
  ASSERT_EQ(ii.setup(in), 0);

  // Rows sum to one.
  std::vector<double> one(n, 1.0), y(n), z(n), Sv(n), STz(n);
  ASSERT_EQ(hydro.ii_S(one.data(), y.data()), 0);
  double err = 0;
  for (int i = 0; i < n; ++i) err = std::max(err, std::fabs(y[i] - 1.0));
  EXPECT_LT(gmax(err), 1e-12) << "S 1 != 1";

  // Adjoint and symmetry.
  for (int i = 0; i < n; ++i) y[i] = std::sin(7.0 * x[D * i]) + hash_uniform(ids[i], 3), z[i] = hash_uniform(ids[i], 4) - 0.5;
  ASSERT_EQ(hydro.ii_S(y.data(), Sv.data()), 0);
  ASSERT_EQ(hydro.ii_ST(z.data(), STz.data()), 0);
  const double lhs = gdot(Sv, z), rhs = gdot(y, STz);
  EXPECT_LT(std::fabs(lhs - rhs), 1e-13 * std::fabs(lhs)) << "S^T is not the adjoint of S";
  std::vector<double> Ny(n), Nz(n);
  ASSERT_EQ(hydro.ii_normal(y.data(), Ny.data(), cfg.ii_lambda), 0);
  ASSERT_EQ(hydro.ii_normal(z.data(), Nz.data(), cfg.ii_lambda), 0);
  EXPECT_LT(std::fabs(gdot(Ny, z) - gdot(y, Nz)), 1e-13 * std::fabs(gdot(Ny, z))) << "normal operator not symmetric";
  // Its diagonal, as the shell reports it for Jacobi: e_i^T N e_i by products would be O(N^2);
  // instead check positivity and the Rayleigh bound N_ii >= lambda w_i.
  std::vector<double> dg(n);
  hydro.ii_normal_diagonal(cfg.ii_lambda, dg.data());
  for (int i = 0; i < n; ++i) EXPECT_GT(dg[i], cfg.ii_lambda * hydro.ii_weights()[i]);

  // Assembled S against the shell.
  Mat S;
  ASSERT_EQ(hydro.ii_assemble(comm, &S), 0);
  Vec a, b;
  MatCreateVecs(S, &a, &b);
  double *pa;
  VecGetArray(a, &pa);
  for (int i = 0; i < n; ++i) pa[i] = y[i];
  VecRestoreArray(a, &pa);
  MatMult(S, a, b);
  const double *pb;
  VecGetArrayRead(b, &pb);
  double dS = 0, sc = 0;
  for (int i = 0; i < n; ++i) dS = std::max(dS, std::fabs(pb[i] - Sv[i])), sc = std::max(sc, std::fabs(Sv[i]));
  VecRestoreArrayRead(b, &pb);
  EXPECT_LT(gmax(dS), 1e-13 * gmax(sc)) << "assembled S differs from the shell";
  VecDestroy(&a);
  VecDestroy(&b);
  MatDestroy(&S);

  // Uniform flow: V = u from a perturbed guess.
  std::vector<double> U(D * n), V(D * n), c(n, 1.0);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < D; ++k) U[D * i + k] = 0.3 - 0.2 * k;
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < D; ++k) V[D * i + k] = U[D * i + k] + 0.05 * (hash_uniform(ids[i], 20 + k) - 0.5);
  ASSERT_EQ(ii.solve(U.data(), V.data(), c.data(), ids.data()), 0);
  double dv = 0;
  for (int i = 0; i < D * n; ++i) dv = std::max(dv, std::fabs(V[i] - U[i]));
  EXPECT_LT(gmax(dv), 1e-9) << "a uniform flow is not a fixed point of the solve";
  EXPECT_GE(ii.stats().last_reason, 0);
  ::testing::Test::RecordProperty("krylov", std::to_string(ii.stats().last_krylov));

  // -ii_lambda_mode compression: a weight lambda_i per particle keeps the normal operator symmetric,
  // the assembled operator equal to the shell, and the uniform flow a fixed point.
  Config cl = cfg;
  cl.ii_lambda_local = true;
  cl.ii_lambda_compression = 1.0;
  std::vector<double> dvg(n), crl(n), lam(n);
  for (int i = 0; i < n; ++i) dvg[i] = hash_uniform(ids[i], 30) - 0.5, crl[i] = hash_uniform(ids[i], 31);
  for (int i = 0; i < n; ++i) {
    const double a = std::fabs(dvg[i]), xi = a / (a + crl[i] + 1e-8 * c[i] / H[i]);
    lam[i] = cl.ii_lambda + (cl.ii_lambda_compression - cl.ii_lambda) * xi;
  }
  ASSERT_EQ(hydro.ii_normal(y.data(), Ny.data(), cl.ii_lambda, lam.data()), 0);
  ASSERT_EQ(hydro.ii_normal(z.data(), Nz.data(), cl.ii_lambda, lam.data()), 0);
  EXPECT_LT(std::fabs(gdot(Ny, z) - gdot(y, Nz)), 1e-13 * std::fabs(gdot(Ny, z)))
      << "normal operator with lambda_i not symmetric";
  for (const bool assembled : {false, true}) {
    cl.ii_assembled = assembled;
    IISolver<D> il(comm, cl, hydro);
    ASSERT_EQ(PetscOptionsSetValue(nullptr, "-ii_ksp_rtol", "1e-11"), 0);
    ASSERT_EQ(il.create(), 0);
    ASSERT_EQ(PetscOptionsClearValue(nullptr, "-ii_ksp_rtol"), 0);
    ASSERT_EQ(il.set_local_lambda(n, dvg.data(), crl.data(), c.data(), H.data()), 0);
    ASSERT_EQ(il.setup(in), 0);
    std::vector<double> Al(n);
    ASSERT_EQ(il.apply_normal_array(y.data(), Al.data()), 0);
    double dA = 0, sA = 0;
    for (int i = 0; i < n; ++i) dA = std::max(dA, std::fabs(Al[i] - Ny[i])), sA = std::max(sA, std::fabs(Ny[i]));
    EXPECT_LT(gmax(dA), 1e-12 * gmax(sA)) << (assembled ? "assembled" : "shell") << " operator with lambda_i";
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < D; ++k) V[D * i + k] = U[D * i + k] + 0.05 * (hash_uniform(ids[i], 40 + k) - 0.5);
    ASSERT_EQ(il.solve(U.data(), V.data(), c.data(), ids.data()), 0);
    dv = 0;
    for (int i = 0; i < D * n; ++i) dv = std::max(dv, std::fabs(V[i] - U[i]));
    EXPECT_LT(gmax(dv), 1e-9) << "uniform flow with lambda_i";
    EXPECT_GT(il.stats().lambda_max, 0.5);
  }
}

} // namespace

TEST(II, OperatorWendlandC4_2D) { check_ii<2>(KernelType::WendlandC4); }
TEST(II, OperatorM4_2D) { check_ii<2>(KernelType::M4); }
TEST(II, OperatorWendlandC2_3D) { check_ii<3>(KernelType::WendlandC2); }
