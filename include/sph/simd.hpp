#pragma once
// Pair selection on the CPU's vector unit (-sph_simd): the squared distances from a particle to a
// run of candidates, compared with support radii, and the indices that pass compacted into a list.
// One source (Highway, src/core/simd.cpp) compiled for AVX2 and for AVX-512 and chosen at run time, next to
// a plain scalar loop. Every path computes r^2 = dx^2 (+ dy^2 (+ dz^2)) with the same fused
// multiply-adds in the same order and makes the same comparisons, so every path gives the same
// lists, bit for bit: the choice changes the speed, never a result.
#include <string>
#include <vector>

namespace sph::simd {

enum class Path { Auto, None, AVX2, AVX512 };

/// Appends to list[n..] the j of [j0, j1) with 0 < r_ij^2 < max(H2[i], H2[j]); returns the new n.
/// x holds the coordinate arrays (the unused ones of a lower dimension may alias x[0]); list needs
/// room for (j1 - j0) + kListPad entries past n.
using CompactFn = int (*)(const double *const x[3], const double *H2, int i, int j0, int j1, int *list,
                          int n);
/// Appends to list[n..] the j of [j0, j1) with |x_j - xi|^2 < R2 (xi itself included); as above.
using GatherFn = int (*)(const double *const x[3], const double *xi, double R2, int j0, int j1, int *list,
                         int n);

/// Entries a kernel may write past the ones it keeps (a whole vector of indices).
inline constexpr int kListPad = 16;

struct PairSelect {
  CompactFn compact = nullptr;
  GatherFn gather = nullptr;
  Path path = Path::None;
};

/// The kernels of one path for dimension dim (1, 2, 3); path must run on this CPU (Auto: the best).
PairSelect pair_select(int dim, Path path);
/// Whether this CPU runs the path (None and Auto always).
bool runs_here(Path path);
/// The best path this CPU runs.
Path best_path();
/// Names in the order of Path: "auto", "none", "avx2", "avx512".
const std::vector<std::string> &path_names();
inline const char *path_name(Path p) {
  return path_names()[static_cast<int>(p)].c_str();
}
/// The paths this CPU runs, best last, as "none avx2 ..." (for messages and the banner).
std::string paths_here();

} // namespace sph::simd
