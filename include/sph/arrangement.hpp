#pragma once
// How a scene's lattice sites become particle positions (-scene_arrangement, issue 35):
//   lattice: the cell centres (every scene's own layout);
//   glass:   a relaxed periodic glass tile (-scene_glass FILE, written by scripts/make_glass) of
//            n_g^d particles, tiled over the scene's lattice in blocks of n_g^d sites;
//   random:  one point uniformly at random in every lattice cell (the glass generator's start).
// A glass tile maps onto the block's sites one to one by sorting: its particles sorted along the last
// axis fill n_g slabs, each slab sorted along the next axis fills n_g rows, each row sorted along x
// gives the sites. So every site keeps its index, ID, mass and region, and the scene's own logic
// (equal-mass stretching, IDs, the sites it picks by index) stays as it is; the particle moves by at
// most about a spacing from the cell centre. A block cut by the region's edge keeps its first slabs,
// which cover that part of the tile; a position beyond the region's far edge is reflected back in.
#include <string>
#include <vector>

#include "sph/config.hpp"

namespace sph {

class Arrangement {
public:
  /// The arrangement cfg asks for (the glass read once per file and kept); problem() is empty when usable.
  static const Arrangement &of(const Config &cfg);
  /// Why the arrangement cannot be used (a one-line error naming the option or file), or empty.
  const std::string &problem() const { return problem_; }
  bool is_lattice() const { return kind_ == Kind::Lattice; }
  /// Displacement of lattice site (i, j, k) of a region from its cell centre, in units of the spacing,
  /// and for glass within the region's n sites per axis (n < 0: unbounded, no reflection).
  void offset(int dim, const long long ijk[3], const long long n[3], double delta[3]) const;
  /// The glass's sites per axis (0 unless glass).
  int glass_n() const { return n_g_; }

private:
  enum class Kind { Lattice, Glass, Random };
  Kind kind_ = Kind::Lattice;
  int dim_ = 0, n_g_ = 0;
  unsigned long long seed_ = 0;
  std::vector<double> tile_; // n_g^dim sites x 3: the glass position in units of the tile, [0, 1)
  std::string problem_;
  void load_glass(const Config &cfg);
};

/// Displacement of 2-D site (i, j) of an nx x ny region, in units of its spacing (0 on the lattice): for
/// the scenes that place their lattices themselves (square, contact, KH), which add it to their positions.
inline void site_offset(const Arrangement &arr, long long i, long long j, long long nx, long long ny, double d[3]) {
  d[0] = d[1] = d[2] = 0.0;
  if (arr.is_lattice()) return;
  const long long ijk[3] = {i, j, 0}, nn[3] = {nx, ny, 1};
  arr.offset(2, ijk, nn, d);
}

/// Calls f(i, j, k, x) for the sites of an n[0] x n[1] x n[2] lattice of spacing dx from lo, each
/// placed by the run's -scene_arrangement (the cell centres for lattice); axes beyond dim are 0.
template <class F>
void for_sites(const Config &cfg, int dim, const int n[3], const double lo[3], const double dx[3], F &&f) {
  const Arrangement &arr = Arrangement::of(cfg);
  const long long nn[3] = {n[0], dim > 1 ? n[1] : 1, dim > 2 ? n[2] : 1};
  for (long long k = 0; k < nn[2]; ++k)
    for (long long j = 0; j < nn[1]; ++j)
      for (long long i = 0; i < nn[0]; ++i) {
        const long long ijk[3] = {i, j, k};
        double d[3] = {0, 0, 0};
        if (!arr.is_lattice()) arr.offset(dim, ijk, nn, d);
        double x[3] = {0, 0, 0};
        for (int a = 0; a < dim; ++a) x[a] = lo[a] + (static_cast<double>(ijk[a]) + 0.5 + d[a]) * dx[a];
        f(static_cast<int>(i), static_cast<int>(j), static_cast<int>(k), x);
      }
}

} // namespace sph
