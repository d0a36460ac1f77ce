// Halo exchange on a periodic lattice (issue 3, acceptance 3): every rank receives exactly the
// lattice points (with their periodic images) of its extended subdomain that it does not own, no
// ghost lies outside the extended subdomain and none arrives twice. Runs on any number of ranks.
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <tuple>
#include <vector>

#include "sph/domain.hpp"
#include "sph/halo.hpp"

using namespace sph;

namespace {

/// Lattice points (k + 1/2) dx, any integer k (periodic images included), in [a, b).
long count_points(double a, double b, double dx) {
  const long lo = static_cast<long>(std::ceil(a / dx - 0.5)), hi = static_cast<long>(std::ceil(b / dx - 0.5));
  return hi - lo;
}

template <int D> void check_halo(int n1, double r_ext) {
  MPI_Comm comm = PETSC_COMM_WORLD;
  int rank;
  MPI_Comm_rank(comm, &rank);
  Box box;
  Domain dom;
  ASSERT_EQ(dom.create(comm, box, D, r_ext, r_ext), 0);
  const double dx = 1.0 / n1;
  std::vector<double> x;
  long total = 1;
  for (int a = 0; a < D; ++a) total *= n1;
  for (long p = 0; p < total; ++p) {
    double y[3] = {0, 0, 0};
    long q = p;
    for (int a = 0; a < D; ++a, q /= n1) y[a] = (q % n1 + 0.5) * dx;
    if (dom.owner(y) == rank)
      for (int a = 0; a < D; ++a) x.push_back(y[a]);
  }
  const int n = static_cast<int>(x.size()) / D;
  Halo halo;
  ASSERT_EQ(halo.plan(dom, x.data(), n, r_ext), 0);
  std::vector<double> ghosts;
  ASSERT_EQ(halo.exchange(
                D,
                [&](int i, const double *shift, double *out) {
                  for (int a = 0; a < D; ++a) out[a] = x[D * i + a] + shift[a];
                },
                ghosts),
            0);
  long ext = 1, own = 1;
  for (int a = 0; a < D; ++a) {
    ext *= count_points(dom.lo[a] - r_ext, dom.hi[a] + r_ext, dx);
    own *= count_points(dom.lo[a], dom.hi[a], dx);
  }
  EXPECT_EQ(own, n) << "owned lattice points";
  EXPECT_EQ(ext - own, halo.n_ghost()) << "ghost count against the shell of the extended subdomain";
  std::set<std::tuple<long, long, long>> seen;
  for (int g = 0; g < halo.n_ghost(); ++g) {
    long key[3] = {0, 0, 0};
    bool inside_own = true;
    for (int a = 0; a < D; ++a) {
      const double y = ghosts[D * g + a];
      EXPECT_GE(y, dom.lo[a] - r_ext);
      EXPECT_LT(y, dom.hi[a] + r_ext);
      inside_own = inside_own && y >= dom.lo[a] && y < dom.hi[a];
      key[a] = std::lround(y / dx * 2.0);
    }
    EXPECT_FALSE(inside_own) << "a ghost inside the own subdomain";
    EXPECT_TRUE(seen.insert({key[0], key[1], key[2]}).second) << "duplicate ghost";
  }
}

} // namespace

TEST(Halo, GhostShell1D) { check_halo<1>(400, 0.0371); }
TEST(Halo, GhostShell2D) { check_halo<2>(80, 0.0723); }
TEST(Halo, GhostShell3D) { check_halo<3>(24, 0.1613); }
