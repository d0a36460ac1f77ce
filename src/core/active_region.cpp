// Block time steps: the particles that can pair with an active one (sph/active_region.hpp).
#include "sph/active_region.hpp"

#include <algorithm>
#include <cmath>

namespace sph {

namespace {

/// Along one axis: out[p] = the largest in[q] over the cells q of the line whose reach covers p,
/// |p - q| <= ceil(in[q] * inv) (in < 0: no reach). Carrying the largest reach is exact for the cube
/// each active cell reaches: a larger reach covers at least as far along the other axes.
void cover_line(const float *in, float *out, int base, int stride, int len, double inv, bool wrap) {
  for (int p = 0; p < len; ++p) out[base + p * stride] = -1.0f;
  for (int q = 0; q < len; ++q) {
    const float r = in[base + q * stride];
    if (r < 0) continue;
    const int S = static_cast<int>(std::ceil(r * inv));
    if (wrap && 2 * S + 1 >= len) {
      for (int p = 0; p < len; ++p) out[base + p * stride] = std::max(out[base + p * stride], r);
      continue;
    }
    for (int o = -S; o <= S; ++o) {
      int p = q + o;
      if (wrap) p = (p % len + len) % len;
      else if (p < 0 || p >= len) continue;
      out[base + p * stride] = std::max(out[base + p * stride], r);
    }
  }
}

/// Along one axis: the Chebyshev distance transform, out[p] = min over q of max(|p - q|, in[q]),
/// capped at cap.
void distance_line(const int *in, int *out, int base, int stride, int len, int cap, bool wrap) {
  auto at = [&](int q) {
    if (wrap) q = (q % len + len) % len;
    else if (q < 0 || q >= len) return cap;
    return in[base + q * stride];
  };
  for (int p = 0; p < len; ++p) {
    int best = cap;
    for (int o = 0; o < best; ++o) // (by increasing distance: none further can do better)
      best = std::min(best, std::max(o, std::min(at(p - o), at(p + o))));
    out[base + p * stride] = best;
  }
}

} // namespace

PetscErrorCode ActiveRegion::select(MPI_Comm comm, const Box &box, int dim, int n, const double *x, const double *H,
                                    const char *active, double margin, double limit, std::vector<int> *keep) {
  PetscFunctionBeginUser;
  // Cells of about limit / 3, at most 2^15 (the grid's passes stay cheaper than the particles').
  const double cap = 32768.0;
  double want = 1;
  for (int a = 0; a < dim; ++a) want *= std::max(1.0, std::floor(box.length[a] / (limit / 3.0)));
  const double scale = want > cap ? std::pow(cap / want, 1.0 / dim) : 1.0;
  int total = 1;
  double edge_min = 0;
  for (int a = 0; a < 3; ++a) {
    n_[a] = a < dim ? std::max(1, static_cast<int>(std::floor(std::max(1.0, std::floor(box.length[a] / (limit / 3.0))) * scale)))
                    : 1;
    inv_[a] = a < dim ? n_[a] / box.length[a] : 0.0;
    if (a < dim) edge_min = a == 0 ? 1.0 / inv_[a] : std::min(edge_min, 1.0 / inv_[a]);
    total *= n_[a];
  }
  cell_of_.resize(n);
  reach_.assign(total, -1.0f);
  for (int a = 0; a < dim; ++a) { // each particle's cell, one axis at a time
    const double lo = box.lo[a], L = box.length[a], inv = inv_[a];
    const int top = n_[a] - 1, mult = a == 0 ? 1 : a == 1 ? n_[0] : n_[0] * n_[1];
    const bool per = box.periodic(a);
    for (int i = 0; i < n; ++i) {
      double y = x[dim * i + a] - lo;
      if (per && (y < 0 || y >= L)) y -= L * std::floor(y / L);
      const int k = y > 0 ? std::min(static_cast<int>(y * inv), top) : 0;
      cell_of_[i] = (a == 0 ? 0 : cell_of_[i]) + mult * k;
    }
  }
  for (int i = 0; i < n; ++i)
    if (active[i])
      reach_[cell_of_[i]] = std::max(reach_[cell_of_[i]], static_cast<float>(margin > 0 ? std::min(limit, margin * H[i]) : limit));
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, reach_.data(), total, MPI_FLOAT, MPI_MAX, comm));
  // The cells each active cell's reach covers, and every cell's distance to the nearest active cell.
  const int dcap = static_cast<int>(std::ceil(1.25 * limit / edge_min)) + 2; // (no support reaches further)
  cover_ = reach_, tmp_.resize(total), dist_.resize(total), itmp_.resize(total);
  for (int c = 0; c < total; ++c) dist_[c] = reach_[c] >= 0 ? 0 : dcap;
  int stride = 1;
  for (int a = 0; a < dim; ++a) {
    const int len = n_[a];
    for (int hi = 0; hi < total / (stride * len); ++hi) // every line along axis a
      for (int lo = 0; lo < stride; ++lo) {
        const int base = hi * stride * len + lo;
        cover_line(cover_.data(), tmp_.data(), base, stride, len, inv_[a], box.periodic(a));
        distance_line(dist_.data(), itmp_.data(), base, stride, len, dcap, box.periodic(a));
      }
    cover_.swap(tmp_), dist_.swap(itmp_);
    stride *= len;
  }
  // A cell's particles are kept outright when it is covered; otherwise those whose support reaches
  // the nearest active cell.
  for (int c = 0; c < total; ++c) tmp_[c] = cover_[c] >= 0 ? -1.0f : static_cast<float>((dist_[c] - 1) * edge_min);
  keep->resize(n);
  int kept = 0;
  for (int i = 0; i < n; ++i) {
    (*keep)[kept] = i;
    kept += H[i] > tmp_[cell_of_[i]];
  }
  keep->resize(kept);
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace sph
