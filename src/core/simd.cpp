// Pair selection kernels (include/sph/simd.hpp): one Highway source, compiled by foreach_target for
// every x86 target at least as good as the build's baseline (AVX2 with the default x86-64-v3 build,
// and AVX-512), plus a scalar loop. r^2 is built as d0*d0, then fma(d1, d1, .), then fma(d2, d2, .)
// on every path (Highway's MulAdd is the fused operation on these targets, std::fma the scalar one),
// so the comparisons see the same bits everywhere.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "core/simd.cpp"
#include <hwy/foreach_target.h> // IWYU pragma: keep

#include <hwy/highway.h>

#include "sph/simd.hpp"

HWY_BEFORE_NAMESPACE();
namespace sph::simd::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// Squared distances from (p0, p1, p2) to the lanes at j: whole vectors (Full) or the first lanes of
// a run's tail (masked loads give zero elsewhere, and nothing past the run is read).
template <int D, bool Full, class DD, class V, class M>
HWY_INLINE V lane_r2(DD dd, V p0, V p1, V p2, const double *const x[3], int j, M m) {
  auto load = [&](const double *a) { return Full ? hn::LoadU(dd, a + j) : hn::MaskedLoad(m, dd, a + j); };
  const V d0 = hn::Sub(p0, load(x[0]));
  V r2 = hn::Mul(d0, d0);
  if constexpr (D > 1) {
    const V d1 = hn::Sub(p1, load(x[1]));
    r2 = hn::MulAdd(d1, d1, r2);
  }
  if constexpr (D > 2) {
    const V d2 = hn::Sub(p2, load(x[2]));
    r2 = hn::MulAdd(d2, d2, r2);
  }
  return r2;
}

// Stores the indices j + lane of the lanes set in `in`, in lane order (and unspecified values after
// them, up to a whole vector: kListPad); returns how many. AVX-512 has a compress instruction; with
// AVX2's four lanes a table of the 16 cases is faster than Highway's general compress, which rebuilds
// its table on every call (GCC 12, Highway 1.0).
#if HWY_TARGET == HWY_AVX2
alignas(16) constexpr int32_t kLanesOf[16][4] = {{0, 0, 0, 0}, {0, 0, 0, 0}, {1, 0, 0, 0}, {0, 1, 0, 0},
                                                 {2, 0, 0, 0}, {0, 2, 0, 0}, {1, 2, 0, 0}, {0, 1, 2, 0},
                                                 {3, 0, 0, 0}, {0, 3, 0, 0}, {1, 3, 0, 0}, {0, 1, 3, 0},
                                                 {2, 3, 0, 0}, {0, 2, 3, 0}, {1, 2, 3, 0}, {0, 1, 2, 3}};
#endif
template <class DD, class M> HWY_INLINE int store_indices(DD dd, M in, int j, int *out) {
  uint8_t bits[8] = {0};
  hn::StoreMaskBits(dd, in, bits);
#if HWY_TARGET == HWY_AVX2
  const hn::Full128<int32_t> d4;
  hn::StoreU(hn::Add(hn::Load(d4, kLanesOf[bits[0]]), hn::Set(d4, j)), d4, out);
  return static_cast<int>(hwy::PopCount(bits[0]));
#else
  // the register form of compress, then a whole store (on AMD Zen 4/5 the compress into memory is
  // microcoded and several times slower); Iota(0) + j, since GCC builds Iota(j) in memory lane by lane
  const hn::Rebind<int32_t, DD> di; // as many int32 lanes as there are doubles
  const auto m = hn::LoadMaskBits(di, bits);
  hn::StoreU(hn::Compress(hn::Add(hn::Iota(di, 0), hn::Set(di, j)), m), di, out);
  return static_cast<int>(hn::CountTrue(di, m));
#endif
}

template <int D>
int compact(const double *const x[3], const double *H2, int i, int j0, int j1, int *list, int n) {
  const hn::ScalableTag<double> dd;
  const int L = static_cast<int>(hn::Lanes(dd));
  const auto p0 = hn::Set(dd, x[0][i]), p1 = hn::Set(dd, x[1][i]), p2 = hn::Set(dd, x[2][i]);
  const auto Hi2 = hn::Set(dd, H2[i]), zero = hn::Zero(dd);
  const auto all = hn::FirstN(dd, static_cast<size_t>(L));
  int j = j0;
  for (; j + L <= j1; j += L) {
    const auto r2 = lane_r2<D, true>(dd, p0, p1, p2, x, j, all);
    const auto in = hn::And(hn::Or(hn::Lt(r2, Hi2), hn::Lt(r2, hn::LoadU(dd, H2 + j))), hn::Gt(r2, zero));
    n += store_indices(dd, in, j, list + n);
  }
  if (j < j1) { // runs are short: a scalar tail would cost as much as the vectors
    const auto valid = hn::FirstN(dd, static_cast<size_t>(j1 - j));
    const auto r2 = lane_r2<D, false>(dd, p0, p1, p2, x, j, valid);
    const auto in =
        hn::And(valid, hn::And(hn::Or(hn::Lt(r2, Hi2), hn::Lt(r2, hn::MaskedLoad(valid, dd, H2 + j))),
                               hn::Gt(r2, zero)));
    n += store_indices(dd, in, j, list + n);
  }
  return n;
}

template <int D>
int gather(const double *const x[3], const double *xi, double R2, int j0, int j1, int *list, int n) {
  const hn::ScalableTag<double> dd;
  const int L = static_cast<int>(hn::Lanes(dd));
  const auto p0 = hn::Set(dd, xi[0]), p1 = hn::Set(dd, xi[1]), p2 = hn::Set(dd, xi[2]);
  const auto vR2 = hn::Set(dd, R2);
  const auto all = hn::FirstN(dd, static_cast<size_t>(L));
  int j = j0;
  for (; j + L <= j1; j += L)
    n += store_indices(dd, hn::Lt(lane_r2<D, true>(dd, p0, p1, p2, x, j, all), vR2), j, list + n);
  if (j < j1) {
    const auto valid = hn::FirstN(dd, static_cast<size_t>(j1 - j));
    const auto r2 = lane_r2<D, false>(dd, p0, p1, p2, x, j, valid);
    n += store_indices(dd, hn::And(valid, hn::Lt(r2, vR2)), j, list + n);
  }
  return n;
}

PairSelect select(int dim, Path path) {
  PairSelect s;
  s.path = path;
  if (dim == 1)
    s.compact = compact<1>, s.gather = gather<1>;
  else if (dim == 2)
    s.compact = compact<2>, s.gather = gather<2>;
  else
    s.compact = compact<3>, s.gather = gather<3>;
  return s;
}

} // namespace sph::simd::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include <cmath>
#include <cstdlib>

#include <hwy/targets.h>

namespace sph::simd {
namespace {

template <int D> double r2_of(const double *const x[3], const double *p, int j) {
  const double d0 = p[0] - x[0][j];
  double r2 = d0 * d0;
  if constexpr (D > 1) r2 = std::fma(p[1] - x[1][j], p[1] - x[1][j], r2);
  if constexpr (D > 2) r2 = std::fma(p[2] - x[2][j], p[2] - x[2][j], r2);
  return r2;
}

template <int D>
int compact_scalar(const double *const x[3], const double *H2, int i, int j0, int j1, int *list, int n) {
  const double p[3] = {x[0][i], x[1][i], x[2][i]}, Hi2 = H2[i];
  for (int j = j0; j < j1; ++j) {
    const double r2 = r2_of<D>(x, p, j);
    list[n] = j;
    n += (r2 < Hi2 || r2 < H2[j]) && r2 > 0.0;
  }
  return n;
}

template <int D>
int gather_scalar(const double *const x[3], const double *xi, double R2, int j0, int j1, int *list, int n) {
  for (int j = j0; j < j1; ++j) {
    list[n] = j;
    n += r2_of<D>(x, xi, j) < R2;
  }
  return n;
}

PairSelect select_scalar(int dim) {
  PairSelect s;
  if (dim == 1)
    s.compact = compact_scalar<1>, s.gather = gather_scalar<1>;
  else if (dim == 2)
    s.compact = compact_scalar<2>, s.gather = gather_scalar<2>;
  else
    s.compact = compact_scalar<3>, s.gather = gather_scalar<3>;
  return s;
}

// The Highway target that implements a path (0: not compiled in).
int64_t target_of(Path p) {
  if (p == Path::AVX2) return (HWY_TARGETS & HWY_AVX2) ? HWY_AVX2 : 0;
  if (p == Path::AVX512) return (HWY_TARGETS & HWY_AVX3) ? HWY_AVX3 : 0;
  return 0;
}

} // namespace

const std::vector<std::string> &path_names() {
  static const std::vector<std::string> v = {"auto", "none", "avx2", "avx512"};
  return v;
}

// SPH_SIMD_DISABLE=avx512[,avx2] makes the program treat this CPU as lacking those paths, so that the
// fall-backs and their messages can be tested on any machine (tests/regression/simd_paths.sh).
static bool disabled(Path p) {
  const char *env = std::getenv("SPH_SIMD_DISABLE");
  if (!env) return false;
  std::string list = std::string(",") + env + ",";
  return list.find(std::string(",") + path_names()[static_cast<int>(p)] + ",") != std::string::npos;
}

bool runs_here(Path p) {
  if (p == Path::Auto || p == Path::None) return true;
  const int64_t t = target_of(p);
  return t != 0 && (hwy::SupportedTargets() & t) != 0 && !disabled(p);
}

Path best_path() {
  for (Path p : {Path::AVX512, Path::AVX2})
    if (runs_here(p)) return p;
  return Path::None;
}

std::string paths_here() {
  std::string s = "none";
  for (Path p : {Path::AVX2, Path::AVX512})
    if (runs_here(p)) s += std::string(" ") + path_name(p);
  return s;
}

PairSelect pair_select(int dim, Path path) {
  if (path == Path::Auto) path = best_path();
  if (!runs_here(path)) path = Path::None; // callers check runs_here first; never an illegal instruction
  switch (path) {
#if HWY_TARGETS & HWY_AVX3
  case Path::AVX512:
    return N_AVX3::select(dim, path);
#endif
#if HWY_TARGETS & HWY_AVX2
  case Path::AVX2:
    return N_AVX2::select(dim, path);
#endif
  default:
    return select_scalar(dim);
  }
}

} // namespace sph::simd
#endif // HWY_ONCE
