// -scene_arrangement lattice | glass | random: where a scene's lattice sites put their particles
// (include/sph/arrangement.hpp).
#include "sph/arrangement.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <numeric>
#include <tuple>

#include "sph/scene.hpp"
#include "sph/snapshot.hpp"

namespace sph {

namespace {

/// Sorts the particle indices idx[lo, hi) by coordinate `axis` (ties by index: deterministic).
void sort_by(std::vector<long long> &idx, long long lo, long long hi, const std::vector<double> &x, int ncol,
             int axis) {
  std::sort(idx.begin() + lo, idx.begin() + hi, [&](long long a, long long b) {
    const double xa = x[ncol * a + axis], xb = x[ncol * b + axis];
    return xa < xb || (xa == xb && a < b);
  });
}

/// The n_g-th root of N if N is a perfect dim-th power, else 0.
int integer_root(long long N, int dim) {
  const long long r = std::llround(std::pow(static_cast<double>(N), 1.0 / dim));
  for (long long c = std::max(1LL, r - 1); c <= r + 1; ++c) {
    long long p = 1;
    for (int d = 0; d < dim; ++d) p *= c;
    if (p == N) return static_cast<int>(c);
  }
  return 0;
}

} // namespace

void Arrangement::load_glass(const Config &cfg) {
  const std::string &path = cfg.scene_glass;
  if (path.empty()) {
    problem_ = "-scene_arrangement glass needs -scene_glass FILE (make one: scripts/make_glass --dim " +
               std::to_string(cfg.dim) + ")";
    return;
  }
  SnapshotReader r;
  if (!r.open(path, "-scene_glass")) {
    problem_ = r.problem();
    return;
  }
  int ncol = 0;
  const long long N = r.exists("/PartType0/Coordinates") ? r.rows("/PartType0/Coordinates", &ncol) : 0;
  const int fdim = r.exists("/Header") ? static_cast<int>(r.attr("/Header", "Dimension", ncol)) : ncol;
  const std::vector<double> box = r.exists("/Header") ? r.attrs("/Header", "BoxSize") : std::vector<double>();
  const std::string where = "-scene_glass " + path + ": ";
  if (N == 0) problem_ = where + "no /PartType0/Coordinates";
  else if (fdim != cfg.dim)
    problem_ = where + "a " + std::to_string(fdim) + "-D glass for a " + std::to_string(cfg.dim) + "-D run";
  else if (ncol < fdim) problem_ = where + "/PartType0/Coordinates has fewer columns than the dimension";
  else if (box.empty() || !(box[0] > 0)) problem_ = where + "no positive /Header/BoxSize";
  else if (integer_root(N, fdim) == 0)
    problem_ = where + std::to_string(N) + " particles is not n^" + std::to_string(fdim) + " (a cubic tile)";
  for (int a = 1; problem_.empty() && a < fdim && box.size() >= 3; ++a)
    if (std::fabs(box[a] - box[0]) > 1e-12 * box[0]) problem_ = where + "the box is not a cube";
  if (!problem_.empty()) return;
  n_g_ = integer_root(N, fdim);
  std::vector<double> x;
  r.read_rows("/PartType0/Coordinates", 0, N, ncol, x);
  const double L = box[0];
  for (double &v : x) v = v / L - std::floor(v / L); // into [0, 1)
  // Slabs along the last axis, rows along the next, sites along x (see the header).
  std::vector<long long> idx(N);
  std::iota(idx.begin(), idx.end(), 0LL);
  long long group = N;
  for (int axis = fdim - 1; axis >= 0; --axis) {
    for (long long s = 0; s < N; s += group) sort_by(idx, s, s + group, x, ncol, axis);
    group /= n_g_;
  }
  tile_.assign(3 * N, 0.0);
  for (long long s = 0; s < N; ++s)
    for (int a = 0; a < fdim; ++a) tile_[3 * s + a] = x[ncol * idx[s] + a];
}

const Arrangement &Arrangement::of(const Config &cfg) {
  using Key = std::tuple<std::string, std::string, int, int>;
  static std::map<Key, std::unique_ptr<Arrangement>> cache;
  const Key key{cfg.scene_arrangement, cfg.scene_arrangement == "glass" ? cfg.scene_glass : std::string(), cfg.dim,
                cfg.scene_arrangement == "random" ? cfg.scene_seed : 0};
  auto it = cache.find(key);
  if (it != cache.end()) return *it->second;
  auto a = std::make_unique<Arrangement>();
  a->dim_ = cfg.dim;
  if (cfg.scene_arrangement == "glass") {
    a->kind_ = Kind::Glass;
    a->load_glass(cfg);
  } else if (cfg.scene_arrangement == "random") {
    a->kind_ = Kind::Random;
    a->seed_ = static_cast<unsigned long long>(cfg.scene_seed);
  } else if (cfg.scene_arrangement != "lattice") {
    a->problem_ = "-scene_arrangement " + cfg.scene_arrangement + ": not one of lattice, glass, random";
  }
  return *cache.emplace(key, std::move(a)).first->second;
}

void Arrangement::offset(int dim, const long long ijk[3], const long long n[3], double delta[3]) const {
  if (kind_ == Kind::Random) {
    const std::uint64_t site =
        static_cast<std::uint64_t>(ijk[0]) + (static_cast<std::uint64_t>(ijk[1]) << 21) +
        (static_cast<std::uint64_t>(ijk[2]) << 42);
    for (int a = 0; a < dim; ++a) delta[a] = hash_uniform(site, 16 * seed_ + 5 + a) - 0.5;
    return;
  }
  if (kind_ != Kind::Glass || n_g_ == 0) return;
  long long s = 0, stride = 1, t0[3] = {0, 0, 0};
  for (int a = 0; a < dim; ++a) {
    const long long in_tile = ijk[a] % n_g_;
    t0[a] = ijk[a] - in_tile;
    s += in_tile * stride;
    stride *= n_g_;
  }
  for (int a = 0; a < dim; ++a) {
    double pos = static_cast<double>(t0[a]) + n_g_ * tile_[3 * s + a]; // in spacings from the region's start
    if (n[a] > 0 && pos > static_cast<double>(n[a])) pos = 2.0 * static_cast<double>(n[a]) - pos; // cut block
    delta[a] = pos - (static_cast<double>(ijk[a]) + 0.5);
  }
}

} // namespace sph
