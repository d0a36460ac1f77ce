#pragma once
// Implementation of sph::Hydro<D>, its frame (HydroFrame) and its passes (DensityPass, GradientPass,
// ForcePass), included by hydro_1d.cpp, hydro_2d.cpp and hydro_3d.cpp.
#include "sph/hydro.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

#include "physics/formulation.hpp"
#include "physics/pair_dissipation.hpp"
#include "sph/log.hpp"
#include "sph/viscosity.hpp"

namespace sph {

/// Compile-time tags of the force loop's viscosity and conduction forms (std::integral_constant of
/// the enums), so that the dispatch names each form.
template <PairViscosity V> using av_form = std::integral_constant<PairViscosity, V>;
template <PairConduction C> using ac_form = std::integral_constant<PairConduction, C>;

namespace {
constexpr double kListSkin = 1.05; // partner-list radius over the guessed support radius
constexpr double kInf = std::numeric_limits<double>::infinity();
// Block time steps: the change of ln H of an inactive particle over an interval in which div v dt = x,
// from d ln rho / dt = -div v with rho ~ H^-d, bounded by 0.2 as the right-hand side's prediction.
template <int D> inline double predicted_log_H(double x) { return std::min(0.2, std::max(-0.2, x / D)); }
template <int D> inline double ipow(double x) {
  if constexpr (D == 1) return x;
  else if constexpr (D == 2) return x * x;
  else return x * x * x;
}
// x^T G x for a symmetric G given by its upper triangle row by row: 1-D (xx); 2-D (xx, xy, yy);
// 3-D (xx, xy, xz, yy, yz, zz) -- the slope of a velocity gradient along a pair separation.
template <int D>
inline double sym_quadratic(double g0, double g1, double g2, double g3, double g4, double g5, double x0,
                            double x1, double x2) {
  if constexpr (D == 1)
    return g0 * x0 * x0;
  else if constexpr (D == 2)
    return g0 * x0 * x0 + 2.0 * g1 * x0 * x1 + g2 * x1 * x1;
  else
    return g0 * x0 * x0 + g3 * x1 * x1 + g5 * x2 * x2 + 2.0 * (g1 * x0 * x1 + g2 * x0 * x2 + g4 * x1 * x2);
}
// The partner terms of one particle's pair loop. The loops are symmetric (each pair once, both
// particles updated), but GCC vectorises a loop with AVX2 only if it gathers and never scatters: so a
// pair loop writes what partner list[l] receives into column c at col(c)[l], and add_to() adds the
// columns to the partners after the loop (the same additions, in the same order, as in the loop).
class PartnerTerms {
public:
  PartnerTerms(std::vector<double> &buf, int columns, int n) : n_(n) {
    const size_t need = static_cast<size_t>(columns) * static_cast<size_t>(n);
    if (buf.size() < need) buf.resize(2 * need);
    b_ = buf.data();
  }
  double *col(int c) const { return b_ + static_cast<size_t>(c) * n_; }
  /// out[c][list[l] * stride] += col(c)[l] for the first NC columns.
  template <int NC> void add_to(const int *list, double *const *out, int stride = 1) const {
    for (int l = 0; l < n_; ++l) {
      const size_t j = static_cast<size_t>(list[l]) * static_cast<size_t>(stride);
      for (int c = 0; c < NC; ++c) out[c][j] += b_[static_cast<size_t>(c) * n_ + l];
    }
  }

  /// rec[list[l] * stride + o] += col(o)[l], or = max(., col(o)[l]) where MAX, for the offsets o.
  template <bool MAX = false>
  void add_to_records(const int *list, double *rec, int stride, const int *offs, int no) const {
    for (int l = 0; l < n_; ++l) {
      double *r = rec + static_cast<size_t>(list[l]) * static_cast<size_t>(stride);
      for (int c = 0; c < no; ++c) {
        const double v = b_[static_cast<size_t>(offs[c]) * n_ + l];
        if constexpr (MAX)
          r[offs[c]] = r[offs[c]] > v ? r[offs[c]] : v;
        else
          r[offs[c]] += v;
      }
    }
  }

private:
  double *b_ = nullptr;
  int n_ = 0;
};
// Adds a pair loop's partner accelerations (columns 0 .. D-1) and, where du is given, du/dt (column D).
template <int D>
void add_partner_forces(const PartnerTerms &pt, const int *list, std::vector<double> *acc, double *du) {
  double *a[D + 1];
  for (int c = 0; c < D; ++c) a[c] = acc[c].data();
  a[D] = du;
  if (du)
    pt.add_to<D + 1>(list, a);
  else
    pt.add_to<D>(list, a);
}
// Weight of a matrix correction from the isotropy of a symmetric moment matrix M (d x d, row-major):
// iso = lambda_min(M) / mean eigenvalue (1 on a lattice, 0 for a one-sided or collinear
// neighbourhood); 1 for iso >= thr, 0 for iso <= thr/2, linear between.
template <int D> inline double isotropy_weight(const double *M, double thr) {
  double tr = 0;
  for (int a = 0; a < D; ++a) tr += M[a * D + a];
  tr /= D;
  // smallest eigenvalue of the symmetric M (closed forms for D = 2 and 3)
  double lmin = tr;
  if (D == 2) {
    const double hm = 0.5 * (M[0] - M[3]);
    lmin = tr - std::sqrt(hm * hm + M[1] * M[2]);
  } else if (D == 3) {
    // eigenvalues of a symmetric 3x3 (trigonometric form)
    const double p1 = M[1] * M[1] + M[2] * M[2] + M[5] * M[5];
    const double q = tr;
    const double p2 = (M[0] - q) * (M[0] - q) + (M[4] - q) * (M[4] - q) + (M[8] - q) * (M[8] - q) + 2 * p1;
    const double p = std::sqrt(p2 / 6.0);
    if (p > 0) {
      double Bm[9];
      for (int e = 0; e < 9; ++e) Bm[e] = (M[e] - (e % 4 == 0 ? q : 0.0)) / p;
      const double detB = Bm[0] * (Bm[4] * Bm[8] - Bm[5] * Bm[7]) - Bm[1] * (Bm[3] * Bm[8] - Bm[5] * Bm[6]) +
                          Bm[2] * (Bm[3] * Bm[7] - Bm[4] * Bm[6]);
      const double rr = std::clamp(0.5 * detB, -1.0, 1.0);
      const double phi = std::acos(rr) / 3.0;
      lmin = q + 2 * p * std::cos(phi + 2.0 * M_PI / 3.0);
    }
  }
  const double iso = tr > 0 ? lmin / tr : 0.0;
  return std::clamp(2.0 * iso / thr - 1.0, 0.0, 1.0);
}
} // namespace


// Periodic image of an owned position nearest to this rank's subdomain: a particle that has just
// crossed a periodic face (it migrates only after the step) stays next to its subdomain.
template <int D> void HydroFrame<D>::wrap(double *x) const {
  for (int a = 0; a < D; ++a) {
    if (!box_.periodic(a)) continue;
    const double L = box_.length[a];
    const double centre = 0.5 * (dom_.lo[a] + dom_.hi[a]);
    const double k = std::floor((x[a] - centre) / L + 0.5);
    if (k != 0) x[a] -= k * L;
  }
}

/// Counting sort of the raw particles into the nc cells of the grid: the frame order (raw_of_,
/// frame_of_), each cell's start and owned count. The raw order (owned before ghosts) keeps owned
/// particles first; block time steps put the active ones first within those two (sub-buckets), so that
/// an inactive particle's partner search can take the active ones of a cell alone.
template <int D> void HydroFrame<D>::sort_into_cells(int nc) {
  const int ne = n_extra_;
  const int nb = active_mode() ? 4 : 2; // buckets per cell: [owned | ghosts], or [owned active | owned |
                                        // ghost active | ghost]
  std::vector<int> &bucket = scratch_k_;
  bucket.assign(static_cast<size_t>(nb) * nc + 1, 0);
  std::vector<int> &cell_of = raw_of_; // reuse as scratch before it holds the permutation
  std::vector<int> &cid = scratch_i_;
  cid.resize(n_raw_);
  for (int p = 0; p < n_raw_; ++p) {
    int c = 0, mult = 1;
    for (int a = 0; a < D; ++a) {
      int k = static_cast<int>(std::floor((raw_x_[D * p + a] - grid_lo_[a]) / cell_edge_[a]));
      k = std::min(std::max(k, 0), ncell_[a] - 1);
      c += mult * k;
      mult *= ncell_[a];
    }
    c = nb * c + (p < n_own_ ? 0 : nb / 2);
    if (nb == 4) c += raw_extra_[static_cast<size_t>(ne) * p + extra_active_] != 0.0 ? 0 : 1;
    cid[p] = c;
    ++bucket[c + 1];
  }
  for (int b = 0; b < nb * nc; ++b) bucket[b + 1] += bucket[b];
  cell_start_.resize(nc + 1), cell_owned_.resize(nc);
  for (int c = 0; c <= nc; ++c) cell_start_[c] = bucket[nb * c];
  for (int c = 0; c < nc; ++c) cell_owned_[c] = bucket[nb * c + nb / 2] - bucket[nb * c];
  if (nb == 4) { // the active particles of each cell: [start, start + owned) and [start + owned, start + ghosts)
    cell_act_own_.resize(nc), cell_act_ghost_.resize(nc);
    for (int c = 0; c < nc; ++c)
      cell_act_own_[c] = bucket[4 * c + 1] - bucket[4 * c], cell_act_ghost_[c] = bucket[4 * c + 3] - bucket[4 * c + 2];
  }
  cell_of.assign(n_raw_, 0);
  frame_of_.assign(n_raw_, 0);
  {
    std::vector<int> &cursor = scratch_j_;
    cursor.assign(bucket.begin(), bucket.end() - 1);
    for (int p = 0; p < n_raw_; ++p) {
      const int k = cursor[cid[p]]++;
      cell_of[k] = p;
      frame_of_[p] = k;
    }
  }
  if (nb == 4) { // each frame particle's cell
    fcell_.resize(n_raw_);
    for (int p = 0; p < n_raw_; ++p) fcell_[frame_of_[p]] = cid[p] / 4;
  }
}

template <int D> PetscErrorCode HydroFrame<D>::build_frame(const HydroState &in) {
  PetscFunctionBeginUser;
  const double r_ext = halo_depth(); // support radius bound plus the migration skin
  // Halo ghosts: x (shifted), v, m, u, H and the extras (alpha, [alpha_D], [previous acceleration]).
  PetscCall(PetscLogEventBegin(log_events().halo, 0, 0, 0, 0));
  PetscCall(halo_.plan(dom_, raw_x_.data(), n_own_, r_ext));
  const int ne = n_extra_;
  const int stride = 2 * D + 3 + ne;
  PetscCall(halo_.exchange(
      stride,
      [&](int i, const double *shift, double *out) {
        for (int a = 0; a < D; ++a) out[a] = raw_x_[D * i + a] + shift[a];
        for (int a = 0; a < D; ++a) out[D + a] = raw_v_[D * i + a];
        out[2 * D] = raw_m_[i];
        out[2 * D + 1] = raw_u_[i];
        out[2 * D + 2] = raw_H_[i];
        for (int e = 0; e < ne; ++e) out[2 * D + 3 + e] = raw_extra_[static_cast<size_t>(ne) * i + e];
      },
      recv_));
  PetscCall(PetscLogEventEnd(log_events().halo, 0, 0, 0, 0));
  PetscCall(PetscLogEventBegin(log_events().bin, 0, 0, 0, 0));
  const int ng = halo_.n_ghost();
  n_raw_ = n_own_ + ng;
  raw_x_.resize(static_cast<size_t>(D) * n_raw_);
  raw_v_.resize(static_cast<size_t>(D) * n_raw_);
  raw_m_.resize(n_raw_), raw_u_.resize(n_raw_), raw_H_.resize(n_raw_), raw_extra_.resize(static_cast<size_t>(ne) * n_raw_);
  for (int g = 0; g < ng; ++g) {
    const double *rec = &recv_[static_cast<size_t>(stride) * g];
    const int p = n_own_ + g;
    for (int a = 0; a < D; ++a) raw_x_[D * p + a] = rec[a], raw_v_[D * p + a] = rec[D + a];
    raw_m_[p] = rec[2 * D], raw_u_[p] = rec[2 * D + 1], raw_H_[p] = rec[2 * D + 2];
    for (int e = 0; e < ne; ++e) raw_extra_[static_cast<size_t>(ne) * p + e] = rec[2 * D + 3 + e];
  }

  // Mirror ghosts across reflecting walls (mirrors of mirrors give the corner images).
  mirror_source_.clear();
  mirror_axes_.clear();
  const int n_src = n_raw_;
  for (int a = 0; a < D; ++a) {
    if (!box_.mirror(a)) continue;
    for (int side = 0; side < 2; ++side) {
      if (side == 0 && dom_.coord[a] != 0) continue;
      if (side == 1 && dom_.coord[a] != dom_.procs[a] - 1) continue;
      const double wall = side == 0 ? box_.lo[a] : box_.hi(a);
      const int n_now = n_raw_;
      for (int p = 0; p < n_now; ++p) {
        const double dist = side == 0 ? raw_x_[D * p + a] - wall : wall - raw_x_[D * p + a];
        if (!(dist < r_ext)) continue;
        const int q = n_raw_++;
        raw_x_.resize(static_cast<size_t>(D) * n_raw_), raw_v_.resize(static_cast<size_t>(D) * n_raw_);
        raw_m_.push_back(raw_m_[p]), raw_u_.push_back(raw_u_[p]), raw_H_.push_back(raw_H_[p]);
        for (int e = 0; e < ne; ++e) raw_extra_.push_back(raw_extra_[static_cast<size_t>(ne) * p + e]);
        for (int b = 0; b < D; ++b) raw_x_[D * q + b] = raw_x_[D * p + b], raw_v_[D * q + b] = raw_v_[D * p + b];
        raw_x_[D * q + a] = 2.0 * wall - raw_x_[D * p + a];
        raw_v_[D * q + a] = -raw_v_[D * p + a];
        if (extra_accel_ >= 0) raw_extra_[static_cast<size_t>(ne) * q + extra_accel_ + a] *= -1.0; // reflected too
        if (extra_pv_ >= 0) raw_extra_[static_cast<size_t>(ne) * q + extra_pv_ + a] *= -1.0;
        mirror_source_.push_back(p < n_src ? p : mirror_source_[p - n_src]);
        mirror_axes_.push_back((p < n_src ? 0 : mirror_axes_[p - n_src]) ^ (1 << a));
      }
    }
  }
  stats_.ghosts = ng;
  stats_.mirrors = n_raw_ - n_src;

  // Cell grid over the extended subdomain; edge from a low quantile of the support radii.
  std::vector<double> &sample = scratch_d_;
  sample.clear();
  const int step = std::max(1, n_own_ / 4096);
  for (int i = 0; i < n_own_; i += step) sample.push_back(raw_H_[i]);
  double Hq = r_ext;
  if (!sample.empty()) {
    const size_t q = sample.size() / 10;
    std::nth_element(sample.begin(), sample.begin() + static_cast<long>(q), sample.end());
    Hq = sample[q];
  }
  const double edge = std::min(r_ext, std::max(cfg_.cell_factor * kListSkin * Hq, r_ext / 3.0));
  long total = 1;
  for (int a = 0; a < 3; ++a) {
    if (a < D) {
      grid_lo_[a] = dom_.lo[a] - r_ext;
      const double len = dom_.hi[a] - dom_.lo[a] + 2.0 * r_ext;
      ncell_[a] = std::max(1, static_cast<int>(std::floor(len / edge)));
      cell_edge_[a] = len / ncell_[a];
    } else {
      grid_lo_[a] = -kInf, ncell_[a] = 1, cell_edge_[a] = kInf;
    }
    total *= ncell_[a];
  }
  sort_into_cells(static_cast<int>(total));
  for (int a = 0; a < D; ++a) fx_[a].resize(n_raw_), fv_[a].resize(n_raw_), facc_[a].resize(n_raw_);
  fm_.resize(n_raw_), fu_.resize(n_raw_), fH_.resize(n_raw_), falpha_.resize(n_raw_);
  if (extra_alphaD_ >= 0) falphaD_.resize(n_raw_);
  if (extra_accel_ >= 0)
    for (int a = 0; a < D; ++a) fap_[a].resize(n_raw_);
  if (extra_pv_ >= 0)
    for (int a = 0; a < D; ++a) fpv_[a].resize(n_raw_);
  for (int k = 0; k < n_raw_; ++k) {
    const int p = raw_of_[k];
    for (int a = 0; a < D; ++a) fx_[a][k] = raw_x_[D * p + a], fv_[a][k] = raw_v_[D * p + a];
    fm_[k] = raw_m_[p], fu_[k] = raw_u_[p], fH_[k] = raw_H_[p];
    const double *ex = &raw_extra_[static_cast<size_t>(ne) * p];
    falpha_[k] = ex[0];
    if (extra_alphaD_ >= 0) falphaD_[k] = ex[extra_alphaD_];
    if (extra_accel_ >= 0)
      for (int a = 0; a < D; ++a) fap_[a][k] = ex[extra_accel_ + a];
    if (extra_pv_ >= 0)
      for (int a = 0; a < D; ++a) fpv_[a][k] = ex[extra_pv_ + a];
  }
  if (active_mode()) { // block time steps: who is active, and prefix sums for ranges
    fact_.resize(n_raw_), fact_sum_.assign(n_raw_ + 1, 0);
    for (int k = 0; k < n_raw_; ++k) {
      fact_[k] = raw_extra_[static_cast<size_t>(ne) * raw_of_[k] + extra_active_] != 0.0;
      fact_sum_[k + 1] = fact_sum_[k] + fact_[k];
    }
  }
  frho_.assign(n_raw_, 0), fP_.assign(n_raw_, 0), fc_.assign(n_raw_, 0), fgradh_.assign(n_raw_, 0);
  fbalsara_.assign(n_raw_, 1), fdiv_.assign(n_raw_, 0), fcurl_.assign(n_raw_, 0), fngb_.assign(n_raw_, 0);
  PetscCall(PetscLogEventEnd(log_events().bin, 0, 0, 0, 0));
  (void)in;
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> void HydroFrame<D>::cell_of(int k, int cell[3]) const {
  cell[0] = cell[1] = cell[2] = 0;
  for (int a = 0; a < D; ++a) {
    int c = static_cast<int>(std::floor((fx_[a][k] - grid_lo_[a]) / cell_edge_[a]));
    cell[a] = std::min(std::max(c, 0), ncell_[a] - 1);
  }
}

template <int D>
template <class Visit>
void HydroFrame<D>::for_each_cell_run(Visit &&visit) const {
  std::vector<std::pair<int, int>> own, ghost;
  for (int cz = 0; cz < ncell_[2]; ++cz)
    for (int cy = 0; cy < ncell_[1]; ++cy)
      for (int cx = 0; cx < ncell_[0]; ++cx) {
        const int ca = cx + ncell_[0] * (cy + ncell_[1] * cz);
        if (cell_start_[ca] == cell_start_[ca + 1]) continue;
        const bool a_owned = cell_owned_[ca] > 0;
        const double Ha = cell_Hmax_[ca];
        own.clear(), ghost.clear();
        int span[3] = {0, 0, 0};
        for (int d = 0; d < D; ++d) span[d] = static_cast<int>(std::ceil(Ha / cell_edge_[d]));
        for (int oz = -span[2]; oz <= span[2]; ++oz) {
          const int bz = cz + oz;
          if (bz < 0 || bz >= ncell_[2]) continue;
          const double dz = D > 2 ? std::max(0, std::abs(oz) - 1) * cell_edge_[2] : 0.0;
          for (int oy = -span[1]; oy <= span[1]; ++oy) {
            const int by = cy + oy;
            if (by < 0 || by >= ncell_[1]) continue;
            const double dy = D > 1 ? std::max(0, std::abs(oy) - 1) * cell_edge_[1] : 0.0;
            const int row = ncell_[0] * (by + ncell_[1] * bz);
            int run0 = -1, run1 = -1;
            for (int ox = -span[0]; ox <= span[0] + 1; ++ox) {
              const int bx = cx + ox;
              bool ok = ox <= span[0] && bx >= 0 && bx < ncell_[0];
              const int cb = row + bx;
              if (ok) {
                const double Hb = cell_Hmax_[cb];
                const double dxm = std::max(0, std::abs(ox) - 1) * cell_edge_[0];
                // Each pair once, from the cell with the larger maximum support (ties: lower index).
                ok = cb != ca && !(Hb > Ha || (Hb == Ha && cb < ca)) && dxm * dxm + dy * dy + dz * dz < Ha * Ha;
              }
              if (ok) {
                if (run0 < 0) run0 = cb;
                run1 = cb;
              } else if (run0 >= 0) {
                if (a_owned && cell_start_[run0] != cell_start_[run1 + 1])
                  own.emplace_back(cell_start_[run0], cell_start_[run1 + 1]);
                for (int c = run0; c <= run1; ++c)
                  if (cell_owned_[c] > 0) ghost.emplace_back(cell_start_[c], cell_start_[c] + cell_owned_[c]);
                run0 = -1;
              }
            }
          }
        }
        visit(ca, own, ghost);
      }
}

/// Builds, for every particle of the frame (owned ones against all, ghosts against owned ones), the
/// list of partners of its half stencil within max(H_i, H_j) for the support radii whose squares
/// are H2 (CSR in frame order: partners of i at list[start[i] .. start[i+1])).
template <int D> template <class Unused> void HydroFrame<D>::build_neighbour_lists(const std::vector<double> &H2) {
  nbr_start_.assign(n_raw_ + 1, 0);
  size_t used = 0;
  if (nbr_list_.size() < 64 * static_cast<size_t>(n_raw_) + 4096)
    nbr_list_.resize(64 * static_cast<size_t>(n_raw_) + 4096);
  for_each_cell_run(
      [&](int a, const std::vector<std::pair<int, int>> &own, const std::vector<std::pair<int, int>> &ghost) {
        const int i0 = cell_start_[a], iown = i0 + cell_owned_[a], i1 = cell_start_[a + 1];
        size_t cap = static_cast<size_t>(i1 - i0);
        for (const auto &r : own) cap += static_cast<size_t>(r.second - r.first);
        for (const auto &r : ghost) cap += static_cast<size_t>(r.second - r.first);
        const double *const x[3] = {fx_[0].data(), fx_[D > 1 ? 1 : 0].data(), fx_[D > 2 ? 2 : 0].data()};
        const simd::CompactFn compact = select_.compact;
        // Block time steps: only pairs with an active particle; an inactive i lists active partners.
        const bool subset = active_mode();
        bool near_active = !subset || any_active(i0, i1);
        for (const auto &r : own) near_active = near_active || any_active(r.first, r.second);
        for (const auto &r : ghost) near_active = near_active || any_active(r.first, r.second);
        if (!near_active) {
          for (int i = i0; i < i1; ++i) nbr_start_[i + 1] = static_cast<int>(used);
          return;
        }
        for (int i = i0; i < i1; ++i) {
          if (used + cap + simd::kListPad > nbr_list_.size())
            nbr_list_.resize(2 * (used + cap + simd::kListPad));
          int *list = nbr_list_.data() + used;
          int n = 0;
          const bool all = !subset || fact_[i];
          auto add = [&](int j0, int j1) {
            if (all) n = compact(x, H2.data(), i, j0, j1, list, n);
            else if (any_active(j0, j1)) // the active particles of each cell of the range
              for (int c = fcell_[j0]; c < static_cast<int>(cell_owned_.size()) && cell_start_[c] < j1; ++c) {
                const int s = cell_start_[c], g = s + cell_owned_[c];
                const int a0 = std::max(s, j0), a1 = std::min(s + cell_act_own_[c], j1);
                const int b0 = std::max(g, j0), b1 = std::min(g + cell_act_ghost_[c], j1);
                if (a1 > a0) n = compact(x, H2.data(), i, a0, a1, list, n);
                if (b1 > b0) n = compact(x, H2.data(), i, b0, b1, list, n);
              }
          };
          if (i < iown) {
            add(i + 1, i1);
            for (const auto &r : own) add(r.first, r.second);
          } else {
            for (const auto &r : ghost) add(r.first, r.second);
          }
          if (!all) { // keep the active partners
            int kept = 0;
            for (int l = 0; l < n; ++l)
              if (fact_[list[l]]) list[kept++] = list[l];
            n = kept;
          }
          used += static_cast<size_t>(n);
          nbr_start_[i + 1] = static_cast<int>(used);
        }
      });
  // Cells without particles leave no entries; make start monotone for particles never visited.
  for (int i = 0; i < n_raw_; ++i) nbr_start_[i + 1] = std::max(nbr_start_[i + 1], nbr_start_[i]);
}

// One particle i against its partner list: symmetric density sums at fixed H (plus, for DISPH,
// the energy-density sums with weights U = m u, METHODS §3b).
template <int D> template <class K, bool DI> void DensityPass<D>::density_pairs(int i, const int *list, int nlist) {
  const double *x0 = f_.fx_[0].data(), *x1 = f_.fx_[D > 1 ? 1 : 0].data(), *x2 = f_.fx_[D > 2 ? 2 : 0].data();
  const double *v0 = f_.fv_[0].data(), *v1 = f_.fv_[D > 1 ? 1 : 0].data(), *v2 = f_.fv_[D > 2 ? 2 : 0].data();
  const double *H2 = f_.fH2_.data(), *invH = f_.finvH_.data(), *m = f_.fm_.data();
  double *S = f_.sS_.data(), *Sq = f_.sSq_.data(), *Sr = f_.sRho_.data(), *Sdr = f_.sDrho_.data(), *Sdv = f_.sDiv_.data();
  double *C0 = f_.sCurl_[0].data(), *C1 = f_.sCurl_[1].data(), *C2 = f_.sCurl_[2].data(), *N = f_.sCount_.data();
  const double xi0 = x0[i], xi1 = x1[i], xi2 = x2[i], vi0 = v0[i], vi1 = v1[i], vi2 = v2[i];
  const double Hi2 = H2[i], invHi = invH[i], mi = m[i];
  const double *uu = f_.fu_.data();
  double *SU = DI ? f_.sU_.data() : nullptr, *SdU = DI ? f_.sdU_.data() : nullptr;
  const double Ui = DI ? FormulationEq<true>::weight(mi, uu[i]) : 0.0;
  // partner columns: S, Sq, Sr, Sdr, Sdv, N [, C2 [, C0, C1]] [, SU, SdU]
  constexpr int NCURL = D == 3 ? 3 : D == 2 ? 1 : 0, NC = 6 + NCURL + (DI ? 2 : 0);
  const PartnerTerms pt(f_.pair_buf_, NC, nlist);
  double *bS = pt.col(0), *bSq = pt.col(1), *bSr = pt.col(2), *bSdr = pt.col(3), *bSdv = pt.col(4),
         *bN = pt.col(5);
  double *bC2 = pt.col(6), *bC0 = pt.col(7), *bC1 = pt.col(8); // (columns past NC are never read)
  double *bSU = pt.col(6 + NCURL), *bSdU = pt.col(7 + NCURL);
  double s = 0, sq = 0, sr = 0, sdr = 0, sdv = 0, c0 = 0, c1 = 0, c2 = 0, n = 0, su = 0, sdu = 0;
#pragma omp simd reduction(+ : s, sq, sr, sdr, sdv, c0, c1, c2, n, su, sdu)
  for (int l = 0; l < nlist; ++l) {
    const int j = list[l];
    const double dx0 = xi0 - x0[j];
    const double dx1 = D > 1 ? xi1 - x1[j] : 0.0;
    const double dx2 = D > 2 ? xi2 - x2[j] : 0.0;
    const double r2 = dx0 * dx0 + dx1 * dx1 + dx2 * dx2;
    const double in_i = r2 < Hi2 ? 1.0 : 0.0, in_j = r2 < H2[j] ? 1.0 : 0.0;
    const double rinv = 1.0 / std::sqrt(r2), r = r2 * rinv;
    const double qi = r * invHi, qj = r * invH[j];
    const double wi = in_i * K::w(qi), dwi = in_i * K::dw(qi);
    const double wj = in_j * K::w(qj), dwj = in_j * K::dw(qj);
    const double mj = m[j];
    const double dv0 = vi0 - v0[j];
    const double dv1 = D > 1 ? vi1 - v1[j] : 0.0;
    const double dv2 = D > 2 ? vi2 - v2[j] : 0.0;
    const double vdx = dv0 * dx0 + dv1 * dx1 + dv2 * dx2;
    const double cr0 = dv1 * dx2 - dv2 * dx1, cr1 = dv2 * dx0 - dv0 * dx2, cr2 = dv0 * dx1 - dv1 * dx0;
    const double fi = mj * dwi * rinv, fj = mi * dwj * rinv;
    s += wi;
    sq += qi * dwi;
    sr += mj * wi;
    sdr += mj * (D * wi + qi * dwi);
    sdv += fi * vdx;
    if constexpr (D == 3) c0 += fi * cr0, c1 += fi * cr1; // (zero in 1-D and 2-D: not summed)
    if constexpr (D > 1) c2 += fi * cr2;
    n += in_i;
    bS[l] = wj;
    bSq[l] = qj * dwj;
    bSr[l] = mi * wj;
    bSdr[l] = mi * (D * wj + qj * dwj);
    bSdv[l] = fj * vdx;
    if constexpr (D == 3) bC0[l] = fj * cr0, bC1[l] = fj * cr1;
    if constexpr (D > 1) bC2[l] = fj * cr2;
    bN[l] = in_j;
    if constexpr (DI) {
      const double Uj = FormulationEq<true>::weight(mj, uu[j]);
      su += Uj * wi;
      sdu += Uj * (D * wi + qi * dwi);
      bSU[l] = Ui * wj;
      bSdU[l] = Ui * (D * wj + qj * dwj);
    }
  }
  double *const all[11] = {S, Sq, Sr, Sdr, Sdv, N, C2, C0, C1, SU, SdU};
  double *out[NC];
  for (int c = 0; c < 6 + NCURL; ++c) out[c] = all[c];
  if constexpr (DI) out[6 + NCURL] = SU, out[7 + NCURL] = SdU;
  pt.add_to<NC>(list, out);
  S[i] += s, Sq[i] += sq, Sr[i] += sr, Sdr[i] += sdr, Sdv[i] += sdv;
  C0[i] += c0, C1[i] += c1, C2[i] += c2, N[i] += n;
  if constexpr (DI) SU[i] += su, SdU[i] += sdu;
}

// Turns converged sums at H into density, grad-h factor, div v and |curl v| (METHODS §2, §4.3).
template <int D>
template <class K>
void DensityPass<D>::finish_density(int k, double H, bool capped) {
  const double S = f_.sS_[k], Sdn = D * S + f_.sSq_[k], Srho = f_.sRho_[k], Sdrho = f_.sDrho_[k];
  const double CH = K::C / ipow<D>(H);
  const double rho = CH * Srho;
  f_.fH_[k] = H;
  f_.frho_[k] = rho;
  f_.fngb_[k] = f_.sCount_[k];
  // Grad-h factor for h set by the number density (METHODS §2.3, SPHENIX form):
  // ftilde = (H/(d n)) drho/dH / (1 + (H/(d n)) dn/dH) = -Sdrho / (d S - Sdn); f_ij = 1 - ftilde / m_j.
  const double denom = D * S - Sdn;
  const double x_dn = -Sdn / (D * S);
  const bool no_gradh = capped || x_dn < -0.9999 || denom <= 0;
  if (cfg_.formulation == Formulation::DISPH) {
    // Energy density q = sum U_j W(H_i) and its grad-h factor with weights U (f_ij = 1 - ftilde_i / U_j).
    f_.fq_[k] = CH * f_.sU_[k];
    f_.fgradh_[k] = no_gradh ? 0.0 : FormulationEq<true>::gradh(Sdrho, f_.sdU_[k], denom);
  } else {
    f_.fgradh_[k] = no_gradh ? 0.0 : FormulationEq<false>::gradh(Sdrho, 0.0, denom);
  }
  const double dWfac = CH / H; // C / H^(d+1)
  f_.fdiv_[k] = -dWfac * f_.sDiv_[k] / rho;
  const double c0 = f_.sCurl_[0][k], c1 = f_.sCurl_[1][k], c2 = f_.sCurl_[2][k];
  f_.fcurl_[k] = dWfac * (D == 2 ? std::fabs(c2) : std::sqrt(c0 * c0 + c1 * c1 + c2 * c2)) / rho;
  if (D == 1) f_.fcurl_[k] = 0;
}

// An inactive particle of a block-time-step evaluation keeps its last evaluation's density-pass
// results, its density predicted over the time since then (as its support radius, in load_owned;
// the prediction of GADGET-2, Springel 2005).
template <int D> void DensityPass<D>::stored_density(int k) {
  const HydroOutput &o = *f_.stored_;
  const int i = f_.owned_index(f_.raw_of_[k]);
  const double lnH = f_.since_ ? predicted_log_H<D>(o.div_v[i] * f_.since_[i]) : 0.0;
  f_.frho_[k] = o.rho[i] * std::exp(-D * lnH), f_.fgradh_[k] = o.gradh[i], f_.fdiv_[k] = o.div_v[i];
  f_.fcurl_[k] = o.curl_v[i];
  f_.fngb_[k] = o.neighbours[i];
  if (cfg_.formulation == Formulation::DISPH) f_.fq_[k] = o.energy_density[i];
}

// Robust one-sided path for a particle whose support radius moved: gather candidates, Newton on
// G(H) = sum_j w(r_j/H) - target (monotone in H) with bracketing and bisection, sums at the result.
template <int D>
template <class K>
void DensityPass<D>::density_particle(int k, double *need, const int *l1, int n1, const int *l2, int n2, double R_known) {
  const double r_ext = f_.r_cut_;
  const double h_cap = cfg_.h_max > 0 ? std::min(cfg_.h_max, r_ext) : r_ext;
  const double target = std::pow(K::gamma_K * cfg_.eta, D) / K::C; // sum of w(q) at convergence
  double H = std::min(f_.fH_[k], h_cap);
  double R = std::min(r_ext, 1.2 * H);
  int cell[3];
  f_.cell_of(k, cell);
  const double xk[3] = {f_.fx_[0][k], f_.fx_[D > 1 ? 1 : 0][k], f_.fx_[D > 2 ? 2 : 0][k]};
  const double *const x[3] = {f_.fx_[0].data(), f_.fx_[D > 1 ? 1 : 0].data(), f_.fx_[D > 2 ? 2 : 0].data()};
  std::vector<int> &idx = f_.gather_idx_;
  std::vector<double> &dist = f_.gather_r_;
  int n = 0;
  auto gather = [&](double radius) {
    int lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
    for (int a = 0; a < D; ++a) {
      const int span = static_cast<int>(std::ceil(radius / f_.cell_edge_[a]));
      lo[a] = std::max(0, cell[a] - span);
      hi[a] = std::min(f_.ncell_[a] - 1, cell[a] + span);
    }
    n = 0;
    for (int cz = lo[2]; cz <= hi[2]; ++cz)
      for (int cy = lo[1]; cy <= hi[1]; ++cy) {
        const int row = f_.ncell_[0] * (cy + f_.ncell_[1] * cz);
        const int j0 = f_.cell_start_[row + lo[0]], j1 = f_.cell_start_[row + hi[0] + 1];
        if (idx.size() < static_cast<size_t>(n + j1 - j0 + simd::kListPad))
          idx.resize(2 * static_cast<size_t>(n + j1 - j0 + simd::kListPad));
        n = f_.select_.gather(x, xk, radius * radius, j0, j1, idx.data(), n);
      }
    if (dist.size() < static_cast<size_t>(n)) dist.resize(2 * static_cast<size_t>(n));
    for (int l = 0; l < n; ++l) {
      const int j = idx[l];
      double r2 = 0;
      for (int a = 0; a < D; ++a) r2 += (xk[a] - f_.fx_[a][j]) * (xk[a] - f_.fx_[a][j]);
      dist[l] = std::sqrt(r2);
    }
  };
  if (l1 && H <= R_known) {
    // Candidates from the partner lists: complete within R_known (the list skin around the guess).
    R = std::min(R_known, r_ext);
    n = 0;
    if (idx.size() < static_cast<size_t>(n1 + n2 + 1)) idx.resize(2 * static_cast<size_t>(n1 + n2 + 1));
    idx[n++] = k;
    for (int l = 0; l < n1; ++l) idx[n++] = l1[l];
    for (int l = 0; l < n2; ++l) idx[n++] = l2[l];
    if (dist.size() < static_cast<size_t>(n)) dist.resize(2 * static_cast<size_t>(n));
    for (int l = 0; l < n; ++l) {
      const int j = idx[l];
      double r2 = 0;
      for (int a = 0; a < D; ++a) r2 += (xk[a] - f_.fx_[a][j]) * (xk[a] - f_.fx_[a][j]);
      dist[l] = std::sqrt(r2);
    }
  } else {
    gather(R);
  }
  f_.stats_.density_candidates += n;

  double lo = 0, hi = kInf;
  bool capped = false;
  for (int it = 0; it < 200; ++it) {
    double S = 0, Sq = 0;
    const double invH = 1.0 / H;
    const double *d = dist.data();
#pragma omp simd reduction(+ : S, Sq)
    for (int l = 0; l < n; ++l) {
      const double q = d[l] * invH;
      S += K::w(q);
      Sq += q * K::dw(q);
    }
    const double G = S - target;
    if (G < 0) lo = H;
    else hi = H;
    const double dGdH = -Sq * invH; // >= 0
    double Hn;
    if (dGdH > 0) Hn = H - G / dGdH;
    else Hn = G < 0 ? 1.5 * H : 0.5 * H;
    if (!(Hn > lo && Hn < hi)) Hn = std::isfinite(hi) ? 0.5 * (lo + hi) : (G < 0 ? 1.5 * H : 0.5 * (lo + H));
    if (Hn >= h_cap) {
      if (H >= h_cap) { // already at the cap and still too few neighbours
        capped = true;
        break;
      }
      Hn = h_cap;
    }
    if (std::fabs(Hn - H) < cfg_.h_tolerance * H) break;
    H = Hn;
    if (H > R) {
      R = std::min(r_ext, 1.25 * H);
      gather(R);
    }
  }
  if (capped && (cfg_.h_max <= 0 || cfg_.h_max > r_ext)) *need = std::max(*need, 1.3 * r_ext);
  else if (capped)
    ++f_.stats_.h_capped; // (the robust path runs for owned particles only)

  // All density-pass sums at the accepted H (self included through r = 0).
  const double invH = 1.0 / H;
  const double *x0 = f_.fx_[0].data(), *x1 = f_.fx_[D > 1 ? 1 : 0].data(), *x2 = f_.fx_[D > 2 ? 2 : 0].data();
  const double *v0 = f_.fv_[0].data(), *v1 = f_.fv_[D > 1 ? 1 : 0].data(), *v2 = f_.fv_[D > 2 ? 2 : 0].data();
  const double *m = f_.fm_.data(), *d = dist.data();
  const int *id = idx.data();
  const double vk0 = v0[k], vk1 = v1[k], vk2 = v2[k];
  const double *uu = f_.fu_.data();
  double S = 0, Sq = 0, Srho = 0, Sdrho = 0, Sdiv = 0, C0 = 0, C1 = 0, C2 = 0, count = 0, SU = 0, SdU = 0;
#pragma omp simd reduction(+ : S, Sq, Srho, Sdrho, Sdiv, C0, C1, C2, count, SU, SdU)
  for (int l = 0; l < n; ++l) {
    const int j = id[l];
    const double r = d[l], q = r * invH;
    const double w = K::w(q), dw = K::dw(q);
    const double mj = m[j];
    S += w;
    Sq += q * dw;
    Srho += mj * w;
    Sdrho += mj * (D * w + q * dw);
    SU += FormulationEq<true>::weight(mj, uu[j]) * w;
    SdU += FormulationEq<true>::weight(mj, uu[j]) * (D * w + q * dw);
    count += q < 1.0 ? 1.0 : 0.0;
    const double f = r > 0 ? mj * dw / r : 0.0;
    const double dx0 = xk[0] - x0[j], dv0 = vk0 - v0[j];
    const double dx1 = D > 1 ? xk[1] - x1[j] : 0.0, dv1 = D > 1 ? vk1 - v1[j] : 0.0;
    const double dx2 = D > 2 ? xk[2] - x2[j] : 0.0, dv2 = D > 2 ? vk2 - v2[j] : 0.0;
    Sdiv += f * (dv0 * dx0 + dv1 * dx1 + dv2 * dx2);
    C0 += f * (dv1 * dx2 - dv2 * dx1);
    C1 += f * (dv2 * dx0 - dv0 * dx2);
    C2 += f * (dv0 * dx1 - dv1 * dx0);
  }
  f_.sS_[k] = S, f_.sSq_[k] = Sq, f_.sRho_[k] = Srho, f_.sDrho_[k] = Sdrho, f_.sDiv_[k] = Sdiv, f_.sCount_[k] = count;
  f_.sCurl_[0][k] = C0, f_.sCurl_[1][k] = C1, f_.sCurl_[2][k] = C2;
  if (cfg_.formulation == Formulation::DISPH) f_.sU_[k] = SU, f_.sdU_[k] = SdU;
  finish_density<K>(k, H, capped);
}

template <int D>
template <class K>
PetscErrorCode DensityPass<D>::density_pass(double *need) {
  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(log_events().density, 0, 0, 0, 0));
  *need = 0;
  const int nc = static_cast<int>(f_.cell_owned_.size());
  const double r_ext = f_.r_cut_;
  const double h_cap = cfg_.h_max > 0 ? std::min(cfg_.h_max, r_ext) : r_ext;
  // Symmetric pass at the guessed H for all particles (ghosts carry their owner's guess).
  f_.fH2_.resize(f_.n_raw_), f_.finvH_.resize(f_.n_raw_);
  for (int k = 0; k < f_.n_raw_; ++k) {
    f_.fH_[k] = std::min(f_.fH_[k], h_cap);
    f_.fH2_[k] = f_.fH_[k] * f_.fH_[k];
    f_.finvH_[k] = 1.0 / f_.fH_[k];
  }
  f_.cell_Hmax_.assign(nc, 0.0);
  for (int c = 0; c < nc; ++c)
    for (int k = f_.cell_start_[c]; k < f_.cell_start_[c + 1]; ++k)
      f_.cell_Hmax_[c] = std::max(f_.cell_Hmax_[c], kListSkin * f_.fH_[k]);
  const bool disph = cfg_.formulation == Formulation::DISPH;
  for (std::vector<double> *v : {&f_.sS_, &f_.sSq_, &f_.sRho_, &f_.sDrho_, &f_.sDiv_, &f_.sCurl_[0], &f_.sCurl_[1], &f_.sCurl_[2], &f_.sCount_})
    v->assign(f_.n_raw_, 0.0);
  if (disph) f_.sU_.assign(f_.n_raw_, 0.0), f_.sdU_.assign(f_.n_raw_, 0.0), f_.fq_.assign(f_.n_raw_, 0.0);
  // Partner lists with a skin over the guessed H; the force pass reuses them if H stays inside it.
  f_.fHguess_.assign(f_.fH_.begin(), f_.fH_.end());
  f_.lists_final_ = false;
  {
    std::vector<double> &search = f_.fA_; // scratch: squared search radii
    search.resize(f_.n_raw_);
    for (int k = 0; k < f_.n_raw_; ++k) search[k] = kListSkin * kListSkin * f_.fH2_[k];
    f_.template build_neighbour_lists<void>(search);
  }
  for (int i = 0; i < f_.n_raw_; ++i)
    if (f_.nbr_start_[i + 1] > f_.nbr_start_[i]) {
      if (disph) density_pairs<K, true>(i, &f_.nbr_list_[f_.nbr_start_[i]], f_.nbr_start_[i + 1] - f_.nbr_start_[i]);
      else density_pairs<K, false>(i, &f_.nbr_list_[f_.nbr_start_[i]], f_.nbr_start_[i + 1] - f_.nbr_start_[i]);
    }
  // Newton check per owned particle; accept the guess or redo it on the robust path.
  const double target = std::pow(K::gamma_K * cfg_.eta, D) / K::C;
  long long redo = 0;
  f_.redo_.clear();
  for (int c = 0; c < nc; ++c)
    for (int k = f_.cell_start_[c]; k < f_.cell_start_[c] + f_.cell_owned_[c]; ++k) {
      if (f_.active_mode() && !f_.fact_[k]) {
        stored_density(k);
        continue;
      }
      const double H = f_.fH_[k];
      const double S = f_.sS_[k] + K::w0, Sq = f_.sSq_[k];
      f_.sS_[k] = S; // self term
      f_.sRho_[k] += f_.fm_[k] * K::w0;
      f_.sDrho_[k] += f_.fm_[k] * D * K::w0;
      f_.sCount_[k] += 1;
      if (disph) {
        f_.sU_[k] += FormulationEq<true>::weight(f_.fm_[k], f_.fu_[k]) * K::w0;
        f_.sdU_[k] += FormulationEq<true>::weight(f_.fm_[k], f_.fu_[k]) * D * K::w0;
      }
      const double G = S - target, dGdH = -Sq / H;
      const double Hn = dGdH > 0 ? H - G / dGdH : -1.0;
      if (Hn > 0 && std::fabs(Hn - H) < cfg_.h_tolerance * H && Hn < h_cap) {
        finish_density<K>(k, H, false);
      } else {
        ++redo;
        if (Hn > 0.5 * H && Hn < 2.0 * H) f_.fH_[k] = std::min(Hn, h_cap);
        f_.redo_.push_back(k);
      }
    }
  f_.stats_.h_capped = 0;
  if (!f_.redo_.empty()) {
    // Transposed partner lists of the particles to redo: every j that lists k.
    f_.slot_.assign(f_.n_raw_, -1);
    for (size_t q = 0; q < f_.redo_.size(); ++q) f_.slot_[f_.redo_[q]] = static_cast<int>(q);
    f_.rev_start_.assign(f_.redo_.size() + 1, 0);
    for (int i = 0; i < f_.n_raw_; ++i)
      for (int l = f_.nbr_start_[i]; l < f_.nbr_start_[i + 1]; ++l)
        if (f_.slot_[f_.nbr_list_[l]] >= 0) ++f_.rev_start_[f_.slot_[f_.nbr_list_[l]] + 1];
    for (size_t q = 0; q < f_.redo_.size(); ++q) f_.rev_start_[q + 1] += f_.rev_start_[q];
    f_.rev_list_.resize(f_.rev_start_.back());
    std::vector<int> &cursor = f_.scratch_j_;
    cursor.assign(f_.rev_start_.begin(), f_.rev_start_.end() - 1);
    for (int i = 0; i < f_.n_raw_; ++i)
      for (int l = f_.nbr_start_[i]; l < f_.nbr_start_[i + 1]; ++l) {
        const int q = f_.slot_[f_.nbr_list_[l]];
        if (q >= 0) f_.rev_list_[cursor[q]++] = i;
      }
    for (size_t q = 0; q < f_.redo_.size(); ++q) {
      const int k = f_.redo_[q];
      density_particle<K>(k, need, &f_.nbr_list_[f_.nbr_start_[k]], f_.nbr_start_[k + 1] - f_.nbr_start_[k],
                          f_.rev_list_.data() + f_.rev_start_[q], f_.rev_start_[q + 1] - f_.rev_start_[q],
                          kListSkin * f_.fHguess_[k]);
    }
  }
  f_.stats_.density_redo = redo;
  PetscCall(PetscLogFlops(60.0 * static_cast<double>(f_.stats_.density_candidates)));
  PetscCall(PetscLogEventEnd(log_events().density, 0, 0, 0, 0));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// Partner lists at the support radii themselves: every pair closer than max(H_i, H_j).
template <int D> void HydroFrame<D>::lists_at_support() {
  const int nc = static_cast<int>(cell_owned_.size());
  fH2_.resize(n_raw_);
  for (int k = 0; k < n_raw_; ++k) fH2_[k] = fH_[k] * fH_[k];
  cell_Hmax_.assign(nc, 0.0);
  for (int c = 0; c < nc; ++c)
    for (int k = cell_start_[c]; k < cell_start_[c + 1]; ++k) cell_Hmax_[c] = std::max(cell_Hmax_[c], fH_[k]);
  build_neighbour_lists<void>(fH2_);
}

// Makes the partner lists valid for the converged support radii: the density pass built them with a
// skin over the guessed H; they are rebuilt only if some H outgrew it.
template <int D> void HydroFrame<D>::ensure_lists() {
  if (lists_final_) return;
  bool reuse = true;
  for (int k = 0; k < n_raw_ && reuse; ++k) reuse = fH_[k] <= kListSkin * fHguess_[k];
  if (!reuse) lists_at_support();
  stats_.lists_rebuilt = !reuse;
  lists_final_ = true;
}

template <int D> PetscErrorCode HydroFrame<D>::exchange_derived() {
  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(log_events().halo, 0, 0, 0, 0));
  constexpr int stride = 7;
  PetscCall(halo_.exchange(
      stride,
      [&](int i, const double *, double *out) {
        const int k = frame_of_[i];
        out[0] = fH_[k], out[1] = frho_[k], out[2] = fP_[k], out[3] = fc_[k], out[4] = fgradh_[k];
        out[5] = fbalsara_[k], out[6] = fdiv_[k];
      },
      recv_));
  const int ng = halo_.n_ghost();
  for (int g = 0; g < ng; ++g) {
    const double *rec = &recv_[static_cast<size_t>(stride) * g];
    const int k = frame_of_[n_own_ + g];
    fH_[k] = rec[0], frho_[k] = rec[1], fP_[k] = rec[2], fc_[k] = rec[3], fgradh_[k] = rec[4];
    fbalsara_[k] = rec[5], fdiv_[k] = rec[6];
  }
  const int n_src = n_own_ + ng;
  for (size_t q = 0; q < mirror_source_.size(); ++q) {
    const int k = frame_of_[n_src + static_cast<int>(q)], s = frame_of_[mirror_source_[q]];
    fH_[k] = fH_[s], frho_[k] = frho_[s], fP_[k] = fP_[s], fc_[k] = fc_[s], fgradh_[k] = fgradh_[s];
    fbalsara_[k] = fbalsara_[s], fdiv_[k] = fdiv_[s];
  }
  PetscCall(PetscLogEventEnd(log_events().halo, 0, 0, 0, 0));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// One particle i against the contiguous range [j0, j1): pressure force of density-energy SPH with
// grad-h terms (METHODS §3a, f_ij = 1 - ftilde_i/m_j), the artificial viscosity form AV (PairViscosity;
// Monaghan-Gingold with h = H/2), the conduction form AC, energy equation and signal velocity, applied
// symmetrically to i and j. Branch-free so the j loop vectorises.
template <int D>
template <class K, PairViscosity AV, PairConduction AC, bool DI>
void ForcePass<D>::force_pairs(int i, const int *list, int nlist) {
  const double *x0 = f_.fx_[0].data(), *x1 = f_.fx_[D > 1 ? 1 : 0].data(), *x2 = f_.fx_[D > 2 ? 2 : 0].data();
  const double *v0 = f_.fv_[0].data(), *v1 = f_.fv_[D > 1 ? 1 : 0].data(), *v2 = f_.fv_[D > 2 ? 2 : 0].data();
  double *a0 = f_.facc_[0].data(), *a1 = f_.facc_[D > 1 ? 1 : 0].data(), *a2 = f_.facc_[D > 2 ? 2 : 0].data();
  const double *H2 = f_.fH2_.data(), *invH = f_.finvH_.data(), *dWf = f_.fdWf_.data(), *A = f_.fA_.data();
  const double *m = f_.fm_.data(), *invm = f_.finvm_.data(), *rho = f_.frho_.data(), *c = f_.fc_.data();
  const double *g = f_.fgradh_.data(), *B = f_.fbalsara_.data(), *al = f_.falpha_.data(), *H = f_.fH_.data();
  // SSPH weights are the masses themselves: read them from the same array (one gather less).
  const double *X = DI ? f_.fX_.data() : f_.fm_.data(), *invX = DI ? f_.finvX_.data() : f_.finvm_.data();
  const double *uu = f_.fu_.data(), *P = f_.fP_.data();
  const double *aD = AC == PairConduction::Sphenix ? f_.falphaD_.data() : nullptr;
  const double *Q = AV == PairViscosity::VNR ? f_.fQ_.data() : nullptr; // viscous pressure over rho^2
  const double Qi = AV == PairViscosity::VNR ? Q[i] : 0.0;
  constexpr bool directional = AV == PairViscosity::Directional;
  constexpr bool rec = AV == PairViscosity::ReconstructedM97 || AV == PairViscosity::ReconstructedMG;
  constexpr int NS = D * (D + 1) / 2;
  const double *G0 = rec ? f_.fGs_[0].data() : nullptr, *G1 = rec ? f_.fGs_[NS > 1 ? 1 : 0].data() : nullptr,
               *G2 = rec ? f_.fGs_[NS > 2 ? 2 : 0].data() : nullptr,
               *G3 = rec ? f_.fGs_[NS > 3 ? 3 : 0].data() : nullptr,
               *G4 = rec ? f_.fGs_[NS > 4 ? 4 : 0].data() : nullptr,
               *G5 = rec ? f_.fGs_[NS > 5 ? 5 : 0].data() : nullptr;
  const double *spc = rec ? f_.fspc_.data() : nullptr;
  // i's symmetric gradient: 1-D (xx); 2-D (xx, xy, yy); 3-D (xx, xy, xz, yy, yz, zz)
  const double gi0 = rec ? G0[i] : 0.0, gi1 = rec && NS > 1 ? G1[i] : 0.0, gi2 = rec && NS > 2 ? G2[i] : 0.0,
               gi3 = rec && NS > 3 ? G3[i] : 0.0, gi4 = rec && NS > 4 ? G4[i] : 0.0,
               gi5 = rec && NS > 5 ? G5[i] : 0.0;
  const double spci = rec ? spc[i] : 0.0, rcap = cfg_.av_reconstruct_cap;
  const bool receding = cfg_.av_reconstruct_receding;
  (void)gi0, (void)gi1, (void)gi2, (void)gi3, (void)gi4, (void)gi5, (void)spci, (void)rcap, (void)receding;
  const double noncentral = cfg_.av_torque_correction ? 0.0 : 1.0;
  const double *n0 = directional ? f_.fn1_[0].data() : nullptr, *n1 = directional ? f_.fn1_[D > 1 ? 1 : 0].data() : nullptr,
               *n2 = directional ? f_.fn1_[D > 2 ? 2 : 0].data() : nullptr;
  double *du = f_.fdudt_.data(), *vs = f_.fvsig_.data();
  const double beta = cfg_.av_beta, ac_alpha = cfg_.ac_alpha;
  const double xi0 = x0[i], xi1 = x1[i], xi2 = x2[i], vi0 = v0[i], vi1 = v1[i], vi2 = v2[i];
  const double Hi2 = H2[i], invHi = invH[i], dWi = dWf[i], Ai = A[i], mi = m[i], invmi = invm[i];
  const double gi = g[i], ci = c[i], rhoi = rho[i], ali = al[i], Bi = B[i], Hi = H[i];
  const double Xi = X[i], invXi = invX[i], ui = uu[i], Pi_ = P[i], aDi = AC == PairConduction::Sphenix ? aD[i] : 0.0;
  const double ni0 = directional ? n0[i] : 0.0, ni1 = directional && D > 1 ? n1[i] : 0.0,
               ni2 = directional && D > 2 ? n2[i] : 0.0;
  (void)ni0, (void)ni1, (void)ni2;
  double acc0 = 0, acc1 = 0, acc2 = 0, dui = 0, pairs = 0;
  if (f_.vsig_buf_.size() < static_cast<size_t>(nlist)) f_.vsig_buf_.resize(2 * static_cast<size_t>(nlist));
  double *vsb = f_.vsig_buf_.data();
  // (A max-reduction would keep GCC from vectorising; the pair signal velocities go to a buffer.)
  const PartnerTerms pt(f_.pair_buf_, D + 1, nlist); // the partner's acceleration and du/dt
  double *ba0 = pt.col(0), *ba1 = pt.col(D > 1 ? 1 : 0), *ba2 = pt.col(D > 2 ? 2 : 0), *bdu = pt.col(D);
#pragma omp simd reduction(+ : acc0, acc1, acc2, dui, pairs)
  for (int l = 0; l < nlist; ++l) {
    const int j = list[l];
    const double dx0 = xi0 - x0[j];
    const double dx1 = D > 1 ? xi1 - x1[j] : 0.0;
    const double dx2 = D > 2 ? xi2 - x2[j] : 0.0;
    const double r2 = dx0 * dx0 + dx1 * dx1 + dx2 * dx2;
    const double r2s = r2;
    const double rinv = 1.0 / std::sqrt(r2s), r = r2s * rinv;
    const double msk = ((r2 < Hi2) | (r2 < H2[j])) ? 1.0 : 0.0; // kernel derivatives vanish outside anyway
    const double wi = dWi * K::dw(r * invHi); // dW/dr (H_i), zero outside the support
    const double wj = dWf[j] * K::dw(r * invH[j]);
    const double dv0 = vi0 - v0[j];
    const double dv1 = D > 1 ? vi1 - v1[j] : 0.0;
    const double dv2 = D > 2 ? vi2 - v2[j] : 0.0;
    const double vr = (dv0 * dx0 + dv1 * dx1 + dv2 * dx2) * rinv; // v_ij . xhat_ij
    const double mj = m[j];
    // Pressure force with the formulation's weights X (m for SSPH, U for DISPH) and grad-h
    // factors f_ij = 1 - ftilde_i / X_j (METHODS §3a/§3b): ti = (X_j - ftilde_i) A_i W'_i.
    const double Xj = DI ? X[j] : mj;
    const double ti = (Xj - gi) * Ai * wi;
    const double tj = (Xi - g[j]) * A[j] * wj;
    double F = mi * ti + mj * tj; // pair force on i is -F xhat_ij
    double dui_p = ti * vr, duj_p = tj * vr;
    double T0 = 0, T1 = 0, T2 = 0; // non-central (directional) viscous force on i, if any
    const double cj = c[j];
    const double w = min0(vr); // the approach speed
    const double fij = 1.0 - gi * (DI ? invX[j] : invm[j]), fji = 1.0 - g[j] * invXi;
    if constexpr (AV == PairViscosity::VNR) {
      // von Neumann-Richtmyer-Landshoff viscosity: a bulk viscous pressure q_i added like the
      // pressure (central pair force, its work in the energy equation), nonzero only where the
      // matrix-corrected div v < 0 -- zero in a linear shear flow.
      const double Qj = Q[j];
      F += mi * mj * (Qi * wi + Qj * wj);
      dui_p += mj * Qi * wi * vr;
      duj_p += mi * Qj * wj * vr;
    } else if constexpr (AV != PairViscosity::None) {
      // The grad-h factors f_ij = 1 - g_i / X_j (X = m; DISPH: X = U) turn negative next to a much
      // lighter (SSPH) or colder (DISPH) particle j: the viscosity would then heat negatively and push
      // approaching particles together. Clamped at 0 it stays dissipative; where f >= 0 nothing changes.
      const double gbar = 0.5 * (max0(fij) * wi + max0(fji) * wj);
      const double sw = 0.5 * (Bi + B[j]);
      const double alj = al[j];
      const double alpha_ij = 0.5 * (ali + alj) * sw;
      double wv = w; // the approach speed the viscosity sees
      if constexpr (rec) {
        // Velocities reconstructed linearly to the pair midpoint, v_i - G_i x_ij / 2 and v_j + G_j x_ij / 2
        // (Frontiere, Raskin & Owen 2017; Rosswog 2020; not in METHODS): along xhat the jump becomes
        // vr - phi (q_i + q_j) / (2 r) with q = x_ij . G x_ij, zero for a linear flow. The van Leer
        // limiter phi = 4 q_i q_j / (q_i + q_j)^2 is 0 where the two slopes disagree in sign (particle-scale
        // noise keeps the full jump) and falls off as they differ (across a shock front); it fades out (a
        // rational exp(-z^2)) for pairs closer than the mean spacing s, z = (s - r) / (0.2 h), h = H / 2, so
        // that particles cannot interpenetrate.
        const double qi = sym_quadratic<D>(gi0, gi1, gi2, gi3, gi4, gi5, dx0, dx1, dx2);
        const double qj =
            sym_quadratic<D>(G0[j], NS > 1 ? G1[j] : 0.0, NS > 2 ? G2[j] : 0.0, NS > 3 ? G3[j] : 0.0,
                             NS > 4 ? G4[j] : 0.0, NS > 5 ? G5[j] : 0.0, dx0, dx1, dx2);
        const double qs = qi + qj, qq = qi * qj;
        const double phi = pick(qq > 0.0, 4.0 * qq / (qs * qs), 0.0);
        const double s = pick(spci > spc[j], spci, spc[j]), Hm = pick(Hi > H[j], Hi, H[j]);
        double z = max0((s - r) / (0.1 * Hm));
        z = z * z;
        const double fade = 1.0 / (1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0))));
        // linear: w = min(vr_rec, 0), every pair the reconstructed velocities close is damped (Rosswog's
        // form). Its heating, with the actual vr (energy is conserved), is negative for a receding pair,
        // which can cool cold gas below u = 0 (the Noh implosion stalls). linear_approaching: only
        // approaching pairs, w = max(min(vr_rec, 0), k vr) for vr < 0 (k = -av_reconstruct_cap), else 0:
        // the heating is never negative and w is continuous in vr; k = 1 never exceeds the plain viscosity.
        const double vrr = vr - phi * fade * 0.5 * qs * rinv;
        const double lo = rcap * vr, vn = min0(vrr), vm = pick(vn > lo, vn, lo);
        wv = pick(receding, vn, pick(vr < 0.0, vm, 0.0));
      }
      double Pi;
      if constexpr (AV == PairViscosity::Monaghan97 || AV == PairViscosity::Directional ||
                    AV == PairViscosity::ReconstructedM97) { // the Monaghan-97 signal-velocity form
        Pi = pi_monaghan97(alpha_ij, ci, cj, beta, wv, rhoi + rho[j]);
      } else {
        Pi = pi_monaghan_gingold(alpha_ij, sw, ci, cj, beta, Hi, H[j], wv, r, r2s, rhoi + rho[j]);
      }
      double q = Pi * gbar;
      if constexpr (directional) {
        // Viscosity along the compression axes only: the pair direction E_ij xhat with E_ij the
        // alpha-weighted n n^T of both particles (METHODS §4.9). The torque correction keeps its
        // component along xhat (central, angular momentum conserved); without it the transverse part
        // acts too.
        const double nj0 = n0[j], nj1 = D > 1 ? n1[j] : 0.0, nj2 = D > 2 ? n2[j] : 0.0;
        const double pi_ = (ni0 * dx0 + ni1 * dx1 + ni2 * dx2) * rinv,
                     pj_ = (nj0 * dx0 + nj1 * dx1 + nj2 * dx2) * rinv;
        const double asum = ali + alj, wa = pick(asum > 0, ali / asum, 0.5), wb = 1.0 - wa;
        const double e0 = wa * pi_ * ni0 + wb * pj_ * nj0, e1 = wa * pi_ * ni1 + wb * pj_ * nj1,
                     e2 = wa * pi_ * ni2 + wb * pj_ * nj2; // E_ij xhat
        const double along = (e0 * dx0 + e1 * dx1 + e2 * dx2) * rinv;
        { // transverse part, zero with the torque correction
          const double Fv = noncentral * mi * mj * q;
          T0 = Fv * (e0 - along * dx0 * rinv), T1 = Fv * (e1 - along * dx1 * rinv),
          T2 = Fv * (e2 - along * dx2 * rinv);
          const double vt = dv0 * (e0 - along * dx0 * rinv) + dv1 * (e1 - along * dx1 * rinv) +
                            dv2 * (e2 - along * dx2 * rinv);
          dui_p += noncentral * 0.5 * mj * q * vt;
          duj_p += noncentral * 0.5 * mi * q * vt;
        }
        q *= along;
      }
      F += mi * mj * q;
      dui_p += 0.5 * mj * q * vr;
      duj_p += 0.5 * mi * q * vr;
    }
    if constexpr (AC == PairConduction::Price08) { // pair_dissipation.hpp
      const double k = k_price08(ac_alpha, Pi_, P[j], rhoi + rho[j], ui - uu[j], wi, wj);
      dui_p += mj * k;
      duj_p -= mi * k;
    }
    if constexpr (AC == PairConduction::Sphenix) {
      const double k = k_sphenix(aDi, aD[j], Pi_, P[j], rhoi, rho[j], vr, ui - uu[j], fij * wi, fji * wj);
      dui_p += mj * k;
      duj_p -= mi * k;
    }
    const double Fr = F * rinv;
    acc0 -= Fr * dx0 * invmi + T0 * invmi;
    ba0[l] = Fr * dx0 * invm[j] + T0 * invm[j];
    if constexpr (D > 1) {
      acc1 -= Fr * dx1 * invmi + T1 * invmi;
      ba1[l] = Fr * dx1 * invm[j] + T1 * invm[j];
    }
    if constexpr (D > 2) {
      acc2 -= Fr * dx2 * invmi + T2 * invmi;
      ba2[l] = Fr * dx2 * invm[j] + T2 * invm[j];
    }
    dui += dui_p;
    bdu[l] = duj_p;
    const double vsig = msk * (ci + cj - 3.0 * w);
    vsb[l] = vsig;
    pairs += msk;
  }
  add_partner_forces<D>(pt, list, f_.facc_, du);
  double vsi = vs[i];
  for (int l = 0; l < nlist; ++l) {
    const int j = list[l];
    vs[j] = vs[j] > vsb[l] ? vs[j] : vsb[l];
    vsi = std::max(vsi, vsb[l]);
  }
  a0[i] += acc0;
  if constexpr (D > 1) a1[i] += acc1;
  if constexpr (D > 2) a2[i] += acc2;
  du[i] += dui;
  vs[i] = vsi;
  f_.stats_.pairs += static_cast<long long>(pairs);
}

// -ii_thermal particle: the compression work of the energy equation with the particle velocities V
// instead of the fluid velocity u. force_pairs has added the u-form ti (u_i - u_j).xhat; this adds
// ti ((V - u)_i - (V - u)_j).xhat with the same weights, so du/dt = ti (V_i - V_j).xhat, the rate
// of the SPH density along the particle paths (METHODS §5.5 choice 1). The viscous heating stays
// with u (the viscosity acts on u).
template <int D>
template <class K, bool DI>
void ForcePass<D>::particle_work_pairs(int i, const int *list, int nlist) {
  const double *v0 = f_.fv_[0].data(), *v1 = f_.fv_[D > 1 ? 1 : 0].data(), *v2 = f_.fv_[D > 2 ? 2 : 0].data();
  const double *p0 = f_.fpv_[0].data(), *p1 = f_.fpv_[D > 1 ? 1 : 0].data(), *p2 = f_.fpv_[D > 2 ? 2 : 0].data();
  const double *A = f_.fA_.data(), *g = f_.fgradh_.data(), *X = DI ? f_.fX_.data() : f_.fm_.data();
  double *du = f_.fdudt_.data();
  const double wi0 = p0[i] - v0[i], wi1 = D > 1 ? p1[i] - v1[i] : 0.0, wi2 = D > 2 ? p2[i] - v2[i] : 0.0;
  const double Ai = A[i], gi = g[i], Xi = X[i];
  const PairFrame f = f_.pair_frame();
  const PartnerTerms pt(f_.pair_buf_, 1, nlist);
  double *bdu = pt.col(0);
  double dui = 0;
#pragma omp simd reduction(+ : dui)
  for (int l = 0; l < nlist; ++l) {
    const int j = list[l];
    const PairKernel k = HydroFrame<D>::template pair_kernel<K>(f, i, j);
    const double dw0 = wi0 - (p0[j] - v0[j]);
    const double dw1 = D > 1 ? wi1 - (p1[j] - v1[j]) : 0.0;
    const double dw2 = D > 2 ? wi2 - (p2[j] - v2[j]) : 0.0;
    const double wr = (dw0 * k.dx0 + dw1 * k.dx1 + dw2 * k.dx2) * k.rinv;
    const double ti = (X[j] - gi) * Ai * k.wi, tj = (Xi - g[j]) * A[j] * k.wj;
    dui += ti * wr;
    bdu[l] = tj * wr;
  }
  double *const out[1] = {du};
  pt.add_to<1>(list, out);
  du[i] += dui;
}

template <int D>
template <class K>
inline typename HydroFrame<D>::PairKernel HydroFrame<D>::pair_kernel(const PairFrame &f, int i, int j) {
  PairKernel k;
  k.dx0 = f.x0[i] - f.x0[j];
  k.dx1 = D > 1 ? f.x1[i] - f.x1[j] : 0.0;
  k.dx2 = D > 2 ? f.x2[i] - f.x2[j] : 0.0;
  k.rinv = 1.0 / std::sqrt(k.dx0 * k.dx0 + k.dx1 * k.dx1 + k.dx2 * k.dx2);
  const double r = 1.0 / k.rinv;
  k.wi = f.dWf[i] * K::dw(r * f.invH[i]);
  k.wj = f.dWf[j] * K::dw(r * f.invH[j]);
  return k;
}

// -eos_ambient_pressure P_b: the force of a uniform pressure P_b on the particle volumes, added after
// force_pairs so that the momentum equation sees P - P_b. Both formulations' pressure weights are
// linear in each particle's pressure coefficient (m_k A_k is P_k dV_k/dq_k), so P_b enters as
// B_k = A_k P_b / P_k (fB_); the pair force stays central and antisymmetric (momentum and angular
// momentum are conserved as before). No energy term: u keeps the full P dV work and P_b V joins the
// budget.
template <int D>
template <class K, bool DI>
void ForcePass<D>::ambient_pairs(int i, const int *list, int nlist) {
  double *a0 = f_.facc_[0].data(), *a1 = f_.facc_[D > 1 ? 1 : 0].data(), *a2 = f_.facc_[D > 2 ? 2 : 0].data();
  const double *B = f_.fB_.data(), *m = f_.fm_.data(), *invm = f_.finvm_.data(), *g = f_.fgradh_.data();
  const double *X = DI ? f_.fX_.data() : f_.fm_.data();
  const double gi = g[i], Xi = X[i], mi = m[i], invmi = invm[i], Bi = B[i];
  const PairFrame f = f_.pair_frame();
  const PartnerTerms pt(f_.pair_buf_, D, nlist);
  double *b0 = pt.col(0), *b1 = pt.col(D > 1 ? 1 : 0), *b2 = pt.col(D > 2 ? 2 : 0);
  double acc0 = 0, acc1 = 0, acc2 = 0;
#pragma omp simd reduction(+ : acc0, acc1, acc2)
  for (int l = 0; l < nlist; ++l) {
    const int j = list[l];
    const PairKernel k = HydroFrame<D>::template pair_kernel<K>(f, i, j);
    const double F = mi * (X[j] - gi) * Bi * k.wi + m[j] * (Xi - g[j]) * B[j] * k.wj; // on i: +F xhat_ij
    const double Fr = F * k.rinv;
    acc0 += Fr * k.dx0 * invmi;
    b0[l] = -(Fr * k.dx0 * invm[j]);
    if constexpr (D > 1) {
      acc1 += Fr * k.dx1 * invmi;
      b1[l] = -(Fr * k.dx1 * invm[j]);
    }
    if constexpr (D > 2) {
      acc2 += Fr * k.dx2 * invmi;
      b2[l] = -(Fr * k.dx2 * invm[j]);
    }
  }
  add_partner_forces<D>(pt, list, f_.facc_, nullptr);
  a0[i] += acc0;
  if constexpr (D > 1) a1[i] += acc1;
  if constexpr (D > 2) a2[i] += acc2;
}

// -sph_gradient corrected: the pressure force and its compression work with the linearly corrected
// kernel gradient L_k grad W(H_k) in place of grad W(H_k) (L_k = M_k^-1, the inverse moment matrix:
// the gradient of a linear field is then exact), added after force_pairs as the difference
// (L_k - I) xhat. The pair force stays antisymmetric (momentum conserved) and the work matches it
// (energy conserved); it is not central, so angular momentum is not conserved. CENTRAL keeps only
// the component along xhat, (xhat^T L_k xhat) xhat: central (angular momentum conserved) but no
// longer exact for linear fields off the lattice's symmetry axes.
template <int D>
template <class K, bool DI, bool CENTRAL>
void ForcePass<D>::corrected_pairs(int i, const int *list, int nlist) {
  constexpr int DD = D * D;
  double *a0 = f_.facc_[0].data(), *a1 = f_.facc_[D > 1 ? 1 : 0].data(), *a2 = f_.facc_[D > 2 ? 2 : 0].data();
  const bool pv = f_.extra_pv_ >= 0; // -ii_thermal particle: the work along the particle velocities
  const double *v0 = (pv ? f_.fpv_ : f_.fv_)[0].data(), *v1 = (pv ? f_.fpv_ : f_.fv_)[D > 1 ? 1 : 0].data(),
               *v2 = (pv ? f_.fpv_ : f_.fv_)[D > 2 ? 2 : 0].data();
  const double *A = f_.fA_.data(), *g = f_.fgradh_.data(), *m = f_.fm_.data(), *invm = f_.finvm_.data();
  const double *X = DI ? f_.fX_.data() : f_.fm_.data();
  const double *Lp[9];
  for (int e = 0; e < 9; ++e) Lp[e] = f_.fL_[e < DD ? e : 0].data();
  double *du = f_.fdudt_.data();
  const double Ai = A[i], gi = g[i], Xi = X[i], mi = m[i], invmi = invm[i];
  const double vi0 = v0[i], vi1 = D > 1 ? v1[i] : 0.0, vi2 = D > 2 ? v2[i] : 0.0;
  double Li[9] = {};
  for (int e = 0; e < DD; ++e) Li[e] = Lp[e][i];
  const PairFrame f = f_.pair_frame();
  const PartnerTerms pt(f_.pair_buf_, D + 1, nlist);
  double *b0 = pt.col(0), *b1 = pt.col(D > 1 ? 1 : 0), *b2 = pt.col(D > 2 ? 2 : 0), *bdu = pt.col(D);
  double acc0 = 0, acc1 = 0, acc2 = 0, dui = 0;
#pragma omp simd reduction(+ : acc0, acc1, acc2, dui)
  for (int l = 0; l < nlist; ++l) {
    const int j = list[l];
    const PairKernel k = HydroFrame<D>::template pair_kernel<K>(f, i, j);
    const double e0 = k.dx0 * k.rinv, e1 = k.dx1 * k.rinv, e2 = k.dx2 * k.rinv; // xhat_ij
    // (L - I) xhat for both particles
    double ci0, ci1 = 0, ci2 = 0, cj0, cj1 = 0, cj2 = 0;
    if constexpr (D == 1) {
      ci0 = (Li[0] - 1.0) * e0, cj0 = (Lp[0][j] - 1.0) * e0;
    } else if constexpr (D == 2) {
      ci0 = (Li[0] - 1.0) * e0 + Li[1] * e1, ci1 = Li[2] * e0 + (Li[3] - 1.0) * e1;
      cj0 = (Lp[0][j] - 1.0) * e0 + Lp[1][j] * e1, cj1 = Lp[2][j] * e0 + (Lp[3][j] - 1.0) * e1;
    } else {
      ci0 = (Li[0] - 1.0) * e0 + Li[1] * e1 + Li[2] * e2;
      ci1 = Li[3] * e0 + (Li[4] - 1.0) * e1 + Li[5] * e2;
      ci2 = Li[6] * e0 + Li[7] * e1 + (Li[8] - 1.0) * e2;
      cj0 = (Lp[0][j] - 1.0) * e0 + Lp[1][j] * e1 + Lp[2][j] * e2;
      cj1 = Lp[3][j] * e0 + (Lp[4][j] - 1.0) * e1 + Lp[5][j] * e2;
      cj2 = Lp[6][j] * e0 + Lp[7][j] * e1 + (Lp[8][j] - 1.0) * e2;
    }
    if constexpr (CENTRAL) {
      const double si = ci0 * e0 + ci1 * e1 + ci2 * e2, sj = cj0 * e0 + cj1 * e1 + cj2 * e2;
      ci0 = si * e0, ci1 = si * e1, ci2 = si * e2;
      cj0 = sj * e0, cj1 = sj * e1, cj2 = sj * e2;
    }
    const double ti = (X[j] - gi) * Ai * k.wi, tj = (Xi - g[j]) * A[j] * k.wj;
    const double fi = mi * ti, fj = m[j] * tj; // pair force on i: -(fi ci + fj cj)
    const double F0 = fi * ci0 + fj * cj0, F1 = fi * ci1 + fj * cj1, F2 = fi * ci2 + fj * cj2;
    const double dv0 = vi0 - v0[j], dv1 = D > 1 ? vi1 - v1[j] : 0.0, dv2 = D > 2 ? vi2 - v2[j] : 0.0;
    dui += ti * (dv0 * ci0 + dv1 * ci1 + dv2 * ci2);
    bdu[l] = tj * (dv0 * cj0 + dv1 * cj1 + dv2 * cj2);
    acc0 -= F0 * invmi;
    b0[l] = F0 * invm[j];
    if constexpr (D > 1) {
      acc1 -= F1 * invmi;
      b1[l] = F1 * invm[j];
    }
    if constexpr (D > 2) {
      acc2 -= F2 * invmi;
      b2[l] = F2 * invm[j];
    }
  }
  add_partner_forces<D>(pt, list, f_.facc_, du);
  a0[i] += acc0;
  if constexpr (D > 1) a1[i] += acc1;
  if constexpr (D > 2) a2[i] += acc2;
  du[i] += dui;
}

template <int D>
template <class K>
void ForcePass<D>::force_pass() {
  PetscLogEventBegin(log_events().force, 0, 0, 0, 0);
  for (int a = 0; a < D; ++a) std::fill(f_.facc_[a].begin(), f_.facc_[a].end(), 0.0);
  f_.fdudt_.assign(f_.n_raw_, 0.0);
  f_.fvsig_.resize(f_.n_raw_);
  f_.fH2_.resize(f_.n_raw_), f_.finvH_.resize(f_.n_raw_), f_.fdWf_.resize(f_.n_raw_), f_.fA_.resize(f_.n_raw_), f_.finvm_.resize(f_.n_raw_);
  f_.fX_.resize(f_.n_raw_), f_.finvX_.resize(f_.n_raw_);
  const bool disph = cfg_.formulation == Formulation::DISPH;
  const double gm1 = cfg_.gamma - 1.0;
  for (int k = 0; k < f_.n_raw_; ++k) {
    f_.fvsig_[k] = 2.0 * f_.fc_[k];
    f_.fH2_[k] = f_.fH_[k] * f_.fH_[k];
    f_.finvH_[k] = 1.0 / f_.fH_[k];
    f_.fdWf_[k] = K::C / (ipow<D>(f_.fH_[k]) * f_.fH_[k]);
    f_.finvm_[k] = 1.0 / f_.fm_[k];
    if (disph) { // the formulation's weight X and force factor A (formulation.hpp)
      f_.fX_[k] = FormulationEq<true>::weight(f_.fm_[k], f_.fu_[k]);
      f_.fA_[k] = FormulationEq<true>::force_factor(gm1, f_.fP_[k], f_.frho_[k], f_.fu_[k]);
    } else {
      f_.fX_[k] = FormulationEq<false>::weight(f_.fm_[k], f_.fu_[k]);
      f_.fA_[k] = FormulationEq<false>::force_factor(gm1, f_.fP_[k], f_.frho_[k], f_.fu_[k]);
    }
    f_.finvX_[k] = f_.fX_[k] > 0 ? 1.0 / f_.fX_[k] : 0.0;
  }
  const double Pb = cfg_.ambient_pressure;
  if (Pb > 0) { // the ambient pressure's part of A (formulation.hpp)
    f_.fB_.resize(f_.n_raw_);
    for (int k = 0; k < f_.n_raw_; ++k)
      f_.fB_[k] = disph ? FormulationEq<true>::ambient_factor(Pb, f_.fA_[k], f_.fP_[k], f_.frho_[k])
                     : FormulationEq<false>::ambient_factor(Pb, f_.fA_[k], f_.fP_[k], f_.frho_[k]);
  }
  f_.stats_.pairs = 0;
  f_.ensure_lists();
  // One pass over every particle's partner list, with the formulation as a compile-time flag.
  auto each_list = [&](auto pass) {
    for (int i = 0; i < f_.n_raw_; ++i) {
      const int n = f_.nbr_start_[i + 1] - f_.nbr_start_[i];
      if (!n) continue;
      if (disph) pass(std::true_type{}, i, &f_.nbr_list_[f_.nbr_start_[i]], n);
      else pass(std::false_type{}, i, &f_.nbr_list_[f_.nbr_start_[i]], n);
    }
  };
  auto run = [&](auto av_tag, auto ac_tag) {
    constexpr PairViscosity AV = decltype(av_tag)::value;
    constexpr PairConduction AC = decltype(ac_tag)::value;
    each_list([&](auto di, int i, const int *list, int n) { force_pairs<K, AV, AC, decltype(di)::value>(i, list, n); });
  };
  auto run_ac = [&](auto av_tag) {
    if (cfg_.ac_type == ACType::None) run(av_tag, ac_form<PairConduction::None>{});
    else if (cfg_.ac_type == ACType::Price08) run(av_tag, ac_form<PairConduction::Price08>{});
    else run(av_tag, ac_form<PairConduction::Sphenix>{});
  };
  const bool directional = cfg_.av_switch == AVSwitch::Compression && cfg_.av_directional;
  if (cfg_.av_reconstruct || cfg_.regularise == Regularise::ZeroMean) { // mean spacings (m / rho)^(1/d)
    f_.fspc_.resize(f_.n_raw_);
    for (int k = 0; k < f_.n_raw_; ++k) f_.fspc_[k] = std::pow(f_.fm_[k] / f_.frho_[k], 1.0 / D);
  }
  if (cfg_.av_type == AVType::None) run_ac(av_form<PairViscosity::None>{});
  else if (cfg_.av_reconstruct && cfg_.av_type == AVType::Monaghan97) run_ac(av_form<PairViscosity::ReconstructedM97>{});
  else if (cfg_.av_reconstruct) run_ac(av_form<PairViscosity::ReconstructedMG>{});
  else if (cfg_.av_type == AVType::Monaghan97 && directional) run_ac(av_form<PairViscosity::Directional>{});
  else if (cfg_.av_type == AVType::Monaghan97) run_ac(av_form<PairViscosity::Monaghan97>{});
  else if (cfg_.av_type == AVType::VNR) run_ac(av_form<PairViscosity::VNR>{});
  else run_ac(av_form<PairViscosity::MonaghanGingold>{});
  if (f_.extra_pv_ >= 0) // Imaeda-Inutsuka -ii_thermal particle: the pressure work along the particle paths
    each_list([&](auto di, int i, const int *list, int n) { particle_work_pairs<K, decltype(di)::value>(i, list, n); });
  if (cfg_.gradient == GradientType::Corrected)
    each_list([&](auto di, int i, const int *list, int n) { corrected_pairs<K, decltype(di)::value, false>(i, list, n); });
  else if (cfg_.gradient == GradientType::CorrectedCentral)
    each_list([&](auto di, int i, const int *list, int n) { corrected_pairs<K, decltype(di)::value, true>(i, list, n); });
  if (Pb > 0) // the ambient pressure's force: the momentum equation sees P - P_b
    each_list([&](auto di, int i, const int *list, int n) { ambient_pairs<K, decltype(di)::value>(i, list, n); });
  PetscLogFlops(115.0 * static_cast<double>(f_.stats_.pairs));
  PetscLogEventEnd(log_events().force, 0, 0, 0, 0);
}

// One pair's share of D = -sum m (e_i - e_j) x_ij^T W' / r for a vector field e (velocity, previous
// acceleration): into i's row-major sums s (kept as scalars so that the pair loop's reduction
// vectorises) and j's share into the partner columns P[.][l]. ca, cb: -m_j W'_i / r and -m_i W'_j / r;
// de = e_i - e_j.
template <int D, class PK>
inline void outer_pair(double &s00, double &s01, double &s02, double &s10, double &s11, double &s12,
                       double &s20, double &s21, double &s22, double *const *P, int l, double ca, double cb,
                       double de0, double de1, double de2, const PK &k) {
  s00 += ca * de0 * k.dx0, P[0][l] = cb * de0 * k.dx0;
  if constexpr (D == 2) {
    s01 += ca * de0 * k.dx1, P[1][l] = cb * de0 * k.dx1;
    s10 += ca * de1 * k.dx0, P[2][l] = cb * de1 * k.dx0;
    s11 += ca * de1 * k.dx1, P[3][l] = cb * de1 * k.dx1;
  }
  if constexpr (D == 3) {
    s01 += ca * de0 * k.dx1, P[1][l] = cb * de0 * k.dx1;
    s02 += ca * de0 * k.dx2, P[2][l] = cb * de0 * k.dx2;
    s10 += ca * de1 * k.dx0, P[3][l] = cb * de1 * k.dx0;
    s11 += ca * de1 * k.dx1, P[4][l] = cb * de1 * k.dx1;
    s12 += ca * de1 * k.dx2, P[5][l] = cb * de1 * k.dx2;
    s20 += ca * de2 * k.dx0, P[6][l] = cb * de2 * k.dx0;
    s21 += ca * de2 * k.dx1, P[7][l] = cb * de2 * k.dx1;
    s22 += ca * de2 * k.dx2, P[8][l] = cb * de2 * k.dx2;
  }
}

// Gradient pass over the partner lists at the converged H, for both particles of each pair
// (vectorised): the matrix-corrected estimators of Cullen & Dehnen (2010), METHODS §4.5,
//   D_i = -sum_j m_j v_ij x_ij^T w~_ij, T_i = -sum_j m_j x_ij x_ij^T w~_ij, grad v = D T^-1
// (T symmetric: its upper triangle). MODE 0: only these (the vnr viscosity's div v, the compression
// switch); bit 1 (SPHENIX conduction): also the Laplacian of u and the largest neighbour alpha; bit 2
// (Cullen-Dehnen): also D for the previous accelerations, the limiter sum
// R_i = sum_j sign(div_j) m_j W_ij (H_i) and the CD signal velocity. The max-reductions over j go
// through per-pair buffers (a max-reduction would keep GCC from vectorising).
template <int D>
template <class K, int MODE>
void GradientPass<D>::gradient_pairs(int i, const int *list, int nlist) {
  constexpr bool FULL = MODE & 1, CD = MODE & 2; // FULL: the Laplacian of u and the largest alpha
  const PairFrame f = f_.pair_frame();
  const double *v0 = f_.fv_[0].data(), *v1 = f_.fv_[D > 1 ? 1 : 0].data(), *v2 = f_.fv_[D > 2 ? 2 : 0].data();
  const double *p0 = f_.fap_[0].data(), *p1 = f_.fap_[D > 1 ? 1 : 0].data(), *p2 = f_.fap_[D > 2 ? 2 : 0].data();
  const double *m = f_.fm_.data(), *H2 = f_.fH2_.data(), *invH = f.invH, *rho = f_.frho_.data(), *uu = f_.fu_.data();
  const double *c = f_.fc_.data(), *div = f_.fdiv_.data(), *al = f_.falpha_.data();
  // the record stride, grad_stride_ (int offsets for the vector scatters: S n_raw_ < 2^31, i.e. up to
  // 69 million frame particles per rank, far beyond memory here)
  constexpr int S = CD ? HydroFrame<D>::kGDa + D * D : HydroFrame<D>::kGDa;
  double *acc = f_.grad_acc_.data(), *G[9], *T[9], *A[9];
  for (int e = 0; e < 9; ++e) {
    const int s = e < D * D ? e : 0;
    G[e] = acc + HydroFrame<D>::kGDv + s, T[e] = acc + HydroFrame<D>::kGT + s, A[e] = acc + HydroFrame<D>::kGDa + s;
  }
  double *R = acc + HydroFrame<D>::kGR, *Lap = acc + HydroFrame<D>::kGLap, *Vs = acc + HydroFrame<D>::kGVs, *Am = acc + HydroFrame<D>::kGAm;
  const int is = i * S;
  const double mi = m[i], vi0 = v0[i], vi1 = D > 1 ? v1[i] : 0.0, vi2 = D > 2 ? v2[i] : 0.0;
  const double pi0 = CD ? p0[i] : 0.0, pi1 = CD && D > 1 ? p1[i] : 0.0, pi2 = CD && D > 2 ? p2[i] : 0.0;
  const double Hi2 = H2[i], invHi = invH[i], ui = uu[i], ci = c[i], ali = al[i], mrhoi = 2.0 * mi / rho[i];
  const double sgn_i = div[i] > 0 ? 1.0 : (div[i] < 0 ? -1.0 : 0.0), CWi = K::C * ipow<D>(invHi);
  double g00 = 0, g01 = 0, g02 = 0, g10 = 0, g11 = 0, g12 = 0, g20 = 0, g21 = 0, g22 = 0;
  double t00 = 0, t01 = 0, t02 = 0, t11 = 0, t12 = 0, t22 = 0;
  double h00 = 0, h01 = 0, h02 = 0, h10 = 0, h11 = 0, h12 = 0, h20 = 0, h21 = 0, h22 = 0;
  double r_i = 0, lap_i = 0;
  if ((FULL || CD) && f_.vsig_buf_.size() < 2 * static_cast<size_t>(nlist))
    f_.vsig_buf_.resize(4 * static_cast<size_t>(nlist));
  double *vsb = f_.vsig_buf_.data(), *amb = vsb + nlist;
  // the partner's share of each record entry o goes to column o (PartnerTerms); the offsets each
  // MODE adds to, and the two it raises to a maximum (the largest alpha, the CD signal velocity)
  static const std::vector<int> add_offs = [] {
    std::vector<int> o;
    for (int e = 0; e < D * D; ++e) o.push_back(HydroFrame<D>::kGDv + e);
    for (int a = 0; a < D; ++a)
      for (int b = a; b < D; ++b) o.push_back(HydroFrame<D>::kGT + a * D + b);
    if (FULL) o.push_back(HydroFrame<D>::kGLap);
    if (CD) {
      o.push_back(HydroFrame<D>::kGR);
      for (int e = 0; e < D * D; ++e) o.push_back(HydroFrame<D>::kGDa + e);
    }
    return o;
  }();
  static const std::vector<int> max_offs = [] {
    std::vector<int> o;
    if (FULL) o.push_back(HydroFrame<D>::kGAm);
    if (CD) o.push_back(HydroFrame<D>::kGVs);
    return o;
  }();
  const PartnerTerms pt(f_.pair_buf_, S, nlist);
  double *Gb[9], *Tb[9], *Ab[9];
  for (int e = 0; e < 9; ++e) {
    const int s = e < D * D ? e : 0;
    Gb[e] = pt.col(HydroFrame<D>::kGDv + s), Tb[e] = pt.col(HydroFrame<D>::kGT + s), Ab[e] = pt.col(CD ? HydroFrame<D>::kGDa + s : 0);
  }
  double *Rb = pt.col(HydroFrame<D>::kGR), *Lb = pt.col(HydroFrame<D>::kGLap), *Vb = pt.col(HydroFrame<D>::kGVs), *Amb = pt.col(HydroFrame<D>::kGAm);
#pragma omp simd reduction(+ : g00, g01, g02, g10, g11, g12, g20, g21, g22, t00, t01, t02, t11, t12, t22, h00, h01, \
                               h02, h10, h11, h12, h20, h21, h22, r_i, lap_i)
  for (int l = 0; l < nlist; ++l) {
    const int j = list[l];
    const PairKernel k = HydroFrame<D>::template pair_kernel<K>(f, i, j);
    const double ca = -m[j] * k.wi * k.rinv, cb = -mi * k.wj * k.rinv; // m W' / r at both supports
    const double d0 = vi0 - v0[j], d1 = D > 1 ? vi1 - v1[j] : 0.0, d2 = D > 2 ? vi2 - v2[j] : 0.0;
    outer_pair<D>(g00, g01, g02, g10, g11, g12, g20, g21, g22, Gb, l, ca, cb, d0, d1, d2, k);
    t00 += ca * k.dx0 * k.dx0, Tb[0][l] = cb * k.dx0 * k.dx0;
    if constexpr (D == 2) {
      t01 += ca * k.dx0 * k.dx1, Tb[1][l] = cb * k.dx0 * k.dx1;
      t11 += ca * k.dx1 * k.dx1, Tb[3][l] = cb * k.dx1 * k.dx1;
    }
    if constexpr (D == 3) {
      t01 += ca * k.dx0 * k.dx1, Tb[1][l] = cb * k.dx0 * k.dx1;
      t02 += ca * k.dx0 * k.dx2, Tb[2][l] = cb * k.dx0 * k.dx2;
      t11 += ca * k.dx1 * k.dx1, Tb[4][l] = cb * k.dx1 * k.dx1;
      t12 += ca * k.dx1 * k.dx2, Tb[5][l] = cb * k.dx1 * k.dx2;
      t22 += ca * k.dx2 * k.dx2, Tb[8][l] = cb * k.dx2 * k.dx2;
    }
    const double r2 = k.dx0 * k.dx0 + k.dx1 * k.dx1 + k.dx2 * k.dx2; // the masks: inside H_i, H_j
    const double in_i = r2 < Hi2 ? 1.0 : 0.0, in_j = r2 < H2[j] ? 1.0 : 0.0;
    if constexpr (FULL) {
      lap_i -= ca * (ui - uu[j]) * 2.0 / rho[j];
      Lb[l] = k.wj * k.rinv * mrhoi * (uu[j] - ui);
      amb[l] = in_i * al[j];
      Amb[l] = in_j * ali;
    }
    if constexpr (CD) {
      const double e0 = pi0 - p0[j], e1 = D > 1 ? pi1 - p1[j] : 0.0, e2 = D > 2 ? pi2 - p2[j] : 0.0;
      outer_pair<D>(h00, h01, h02, h10, h11, h12, h20, h21, h22, Ab, l, ca, cb, e0, e1, e2, k);
      const double r = r2 * k.rinv, sgn_j = div[j] > 0 ? 1.0 : (div[j] < 0 ? -1.0 : 0.0);
      r_i += sgn_j * m[j] * CWi * K::w(r * invHi); // the kernel vanishes outside its support
      Rb[l] = sgn_i * mi * K::C * ipow<D>(invH[j]) * K::w(r * invH[j]);
      const double vr = (d0 * k.dx0 + d1 * k.dx1 + d2 * k.dx2) * k.rinv;
      const double vsig = 0.5 * (ci + c[j]) - min0(vr); // >= 0
      vsb[l] = in_i * vsig;
      Vb[l] = in_j * vsig;
    }
  }
  pt.add_to_records(list, acc, S, add_offs.data(), static_cast<int>(add_offs.size()));
  pt.add_to_records<true>(list, acc, S, max_offs.data(), static_cast<int>(max_offs.size()));
  G[0][is] += g00, T[0][is] += t00;
  if constexpr (D == 2) G[1][is] += g01, G[2][is] += g10, G[3][is] += g11, T[1][is] += t01, T[3][is] += t11;
  if constexpr (D == 3) {
    G[1][is] += g01, G[2][is] += g02, G[3][is] += g10, G[4][is] += g11, G[5][is] += g12;
    G[6][is] += g20, G[7][is] += g21, G[8][is] += g22;
    T[1][is] += t01, T[2][is] += t02, T[4][is] += t11, T[5][is] += t12, T[8][is] += t22;
  }
  if constexpr (FULL) {
    double am_i = Am[is];
    for (int l = 0; l < nlist; ++l) am_i = std::max(am_i, amb[l]);
    Am[is] = am_i, Lap[is] += lap_i;
  }
  if constexpr (CD) {
    A[0][is] += h00;
    if constexpr (D == 2) A[1][is] += h01, A[2][is] += h10, A[3][is] += h11;
    if constexpr (D == 3) {
      A[1][is] += h01, A[2][is] += h02, A[3][is] += h10, A[4][is] += h11, A[5][is] += h12;
      A[6][is] += h20, A[7][is] += h21, A[8][is] += h22;
    }
    double vs_i = Vs[is];
    for (int l = 0; l < nlist; ++l) vs_i = std::max(vs_i, vsb[l]);
    Vs[is] = vs_i, R[is] += r_i;
  }
}

// -sph_gradient corrected: the moment matrices M_k = -sum_j V_j x_kj x_kj^T W'(H_k) / r (upper
// triangle), for both particles of each pair (vectorised).
template <int D>
template <class K>
void GradientPass<D>::moment_pairs(int i, const int *list, int nlist) {
  const PairFrame f = f_.pair_frame();
  const double *vol = f_.fvol_.data();
  double *M00 = f_.gM_[0].data(), *M01 = f_.gM_[D > 1 ? 1 : 0].data(), *M02 = f_.gM_[D > 2 ? 2 : 0].data();
  double *M11 = f_.gM_[D > 1 ? D + 1 : 0].data(), *M12 = f_.gM_[D > 2 ? D + 2 : 0].data(), *M22 = f_.gM_[D > 2 ? 8 : 0].data();
  const double Vi = vol[i];
  constexpr int NC = D * (D + 1) / 2; // columns: M00 [, M01, M11 [, M02, M12, M22]]
  const PartnerTerms pt(f_.pair_buf_, NC, nlist);
  double *b00 = pt.col(0), *b01 = pt.col(NC > 1 ? 1 : 0), *b11 = pt.col(NC > 2 ? 2 : 0);
  double *b02 = pt.col(NC > 3 ? 3 : 0), *b12 = pt.col(NC > 4 ? 4 : 0), *b22 = pt.col(NC > 5 ? 5 : 0);
  double s00 = 0, s01 = 0, s02 = 0, s11 = 0, s12 = 0, s22 = 0;
#pragma omp simd reduction(+ : s00, s01, s02, s11, s12, s22)
  for (int l = 0; l < nlist; ++l) {
    const int j = list[l];
    const PairKernel k = HydroFrame<D>::template pair_kernel<K>(f, i, j);
    const double ci = -vol[j] * k.wi * k.rinv, cj = -Vi * k.wj * k.rinv; // W' / r at both supports
    s00 += ci * k.dx0 * k.dx0, b00[l] = cj * k.dx0 * k.dx0;
    if constexpr (D > 1) {
      s01 += ci * k.dx0 * k.dx1, b01[l] = cj * k.dx0 * k.dx1;
      s11 += ci * k.dx1 * k.dx1, b11[l] = cj * k.dx1 * k.dx1;
    }
    if constexpr (D > 2) {
      s02 += ci * k.dx0 * k.dx2, b02[l] = cj * k.dx0 * k.dx2;
      s12 += ci * k.dx1 * k.dx2, b12[l] = cj * k.dx1 * k.dx2;
      s22 += ci * k.dx2 * k.dx2, b22[l] = cj * k.dx2 * k.dx2;
    }
  }
  double *const out[6] = {M00, M01, M11, M02, M12, M22};
  pt.add_to<NC>(list, out);
  M00[i] += s00;
  if constexpr (D > 1) M01[i] += s01, M11[i] += s11;
  if constexpr (D > 2) M02[i] += s02, M12[i] += s12, M22[i] += s22;
}

template <int D>
template <class K>
void GradientPass<D>::gradient_pass() {
  PetscLogEventBegin(log_events().force, 0, 0, 0, 0);
  f_.fH2_.resize(f_.n_raw_), f_.finvH_.resize(f_.n_raw_), f_.fdWf_.resize(f_.n_raw_);
  for (int k = 0; k < f_.n_raw_; ++k) {
    f_.fH2_[k] = f_.fH_[k] * f_.fH_[k];
    f_.finvH_[k] = 1.0 / f_.fH_[k];
    f_.fdWf_[k] = K::C / (ipow<D>(f_.fH_[k]) * f_.fH_[k]);
  }
  f_.ensure_lists();
  if (cfg_.gradient != GradientType::Kernel) { // the formulation's volume: m / rho, or U / q for DISPH
    const bool disph = cfg_.formulation == Formulation::DISPH;
    f_.fvol_.resize(f_.n_raw_);
    for (int k = 0; k < f_.n_raw_; ++k)
      f_.fvol_[k] = disph ? FormulationEq<true>::volume(cfg_.gamma, f_.fm_[k], f_.fu_[k], f_.frho_[k], f_.fP_[k])
                       : FormulationEq<false>::volume(cfg_.gamma, f_.fm_[k], f_.fu_[k], f_.frho_[k], f_.fP_[k]);
    for (int e = 0; e < D * D; ++e) f_.gM_[e].assign(f_.n_raw_, 0.0);
    for (int i = 0; i < f_.n_raw_; ++i) {
      const int n = f_.nbr_start_[i + 1] - f_.nbr_start_[i];
      if (n) moment_pairs<K>(i, &f_.nbr_list_[f_.nbr_start_[i]], n);
    }
    if (!f_.need_gradients_) { // the switches' sums are not needed
      PetscLogEventEnd(log_events().force, 0, 0, 0, 0);
      return;
    }
  }
  const bool cd = cfg_.av_switch == AVSwitch::CullenDehnen;
  const int S = f_.grad_stride_ = cd ? HydroFrame<D>::kGDa + D * D : HydroFrame<D>::kGDa;
  f_.grad_acc_.assign(static_cast<size_t>(S) * f_.n_raw_, 0.0);
  if (cfg_.av_switch == AVSwitch::Compression && cfg_.av_directional)
    for (int a = 0; a < D; ++a) f_.fn1_[a].assign(f_.n_raw_, 0.0);
  for (int k = 0; k < f_.n_raw_; ++k) { // self terms: R includes particle i itself, v_sig >= c_i
    double *g = &f_.grad_acc_[static_cast<size_t>(S) * k];
    g[HydroFrame<D>::kGR] = (f_.fdiv_[k] > 0 ? 1.0 : f_.fdiv_[k] < 0 ? -1.0 : 0.0) * f_.fm_[k] * K::C / ipow<D>(f_.fH_[k]) * K::w0;
    g[HydroFrame<D>::kGVs] = f_.fc_[k];
  }
  // the sums each module needs: the Laplacian of u for SPHENIX conduction, the CD terms for that switch
  const int mode = (conduction_module(cfg_.ac_type).gradients ? 1 : 0) | (cd ? 2 : 0);
  for (int i = 0; i < f_.n_raw_; ++i) {
    const int n = f_.nbr_start_[i + 1] - f_.nbr_start_[i];
    if (!n) continue;
    const int *list = &f_.nbr_list_[f_.nbr_start_[i]];
    if (mode == 0)
      gradient_pairs<K, 0>(i, list, n);
    else if (mode == 1)
      gradient_pairs<K, 1>(i, list, n);
    else if (mode == 2)
      gradient_pairs<K, 2>(i, list, n);
    else
      gradient_pairs<K, 3>(i, list, n);
  }
  PetscLogEventEnd(log_events().force, 0, 0, 0, 0);
}

// Per owned particle: grad v = D T^-1 and the switch indicators from it (METHODS §4.5, §4.9).
template <int D> void GradientPass<D>::finish_gradients(int k, HydroOutput &out, int i) {
  constexpr int DD = D * D;
  double Dm[DD], T[DD], Ti[DD], G[DD] = {}, Ga[DD] = {};
  const double *g = &f_.grad_acc_[static_cast<size_t>(f_.grad_stride_) * k];
  for (int a = 0; a < D; ++a) // T is symmetric: the pairs filled its upper triangle
    for (int b = 0; b < D; ++b)
      Dm[a * D + b] = g[HydroFrame<D>::kGDv + a * D + b], T[a * D + b] = g[HydroFrame<D>::kGT + std::min(a, b) * D + std::max(a, b)];
  const bool ok = invert_matrix(D, T, Ti);
  if (ok)
    for (int a = 0; a < D; ++a)
      for (int b = 0; b < D; ++b)
        for (int c = 0; c < D; ++c) G[a * D + b] += Dm[a * D + c] * Ti[c * D + b];
  if (out.grad_v)
    for (int e = 0; e < DD; ++e) out.grad_v[DD * i + e] = G[e];
  if (cfg_.av_reconstruct) {
    int n = 0;
    for (int a = 0; a < D; ++a)
      for (int b = a; b < D; ++b) f_.fGs_[n++][k] = 0.5 * (G[a * D + b] + G[b * D + a]);
  }
  const double H = f_.fH_[k], cs = f_.fc_[k];
  if (cfg_.av_type == AVType::VNR) {
    // q = alpha B rho h |div v| (c + beta h |div v|) where div v < 0, h = H / 2 (the von Neumann-
    // Richtmyer-Landshoff form with a high-order div v, as Hosono, Saitoh & Makino 2016 use for discs);
    // div v from the matrix-corrected gradient, blended into the kernel estimate where the
    // neighbourhood is one-sided or collinear (T ill-conditioned: a few escaped particles would get
    // an unbounded q), with the isotropy weight of -sph_gradient_isotropy.
    double div = 0;
    for (int a = 0; a < D; ++a) div += G[a * D + a];
    // q > 0 only where the kernel estimate is negative too: the viscous heating of particle k is
    // exactly -Q_k rho_k (kernel div v)_k, so this keeps it >= 0 (with the corrected estimate alone
    // cold gas was cooled below u = 0 in the Sedov blast; taking the smaller compression of the two
    // instead left the Sedov shock 19% behind at 32^3).
    const double w = ok ? isotropy_weight<D>(T, cfg_.gradient_isotropy) : 0.0;
    div = w * div + (1.0 - w) * f_.fdiv_[k];
    const double h = 0.5 * H, s = div < 0 && f_.fdiv_[k] < 0 ? -div * h : 0.0;
    f_.fQ_[k] = f_.falpha_[k] * f_.fbalsara_[k] * s * (cs + cfg_.av_beta * s) / f_.frho_[k];
  }
  if (cfg_.av_switch == AVSwitch::CullenDehnen) {
    if (ok)
      for (int a = 0; a < D; ++a)
        for (int b = 0; b < D; ++b)
          for (int c = 0; c < D; ++c) Ga[a * D + b] += g[HydroFrame<D>::kGDa + a * D + c] * Ti[c * D + b];
    const double R = g[HydroFrame<D>::kGR] / f_.frho_[k];
    if (out.alpha_loc)
      out.alpha_loc[i] = ok ? cullen_dehnen_alpha_loc(D, G, Ga, R, g[HydroFrame<D>::kGVs], H, cfg_.av_alpha_max) : 0.0;
    if (out.vsig_cd) out.vsig_cd[i] = g[HydroFrame<D>::kGVs];
  }
  if (cfg_.av_switch == AVSwitch::Compression) {
    const CompressionIndicator ci = compression_indicator(D, G, cs, H, cfg_.compression_epsilon);
    if (out.comp_indicator) out.comp_indicator[i] = ci.indicator;
    if (out.comp_mach) out.comp_mach[i] = ci.mach;
    if (cfg_.av_directional)
      for (int a = 0; a < D; ++a) f_.fn1_[a][k] = ci.n1[a];
  }
  if (out.laplace_u) out.laplace_u[i] = g[HydroFrame<D>::kGLap];
  if (out.alpha_max_ngb) out.alpha_max_ngb[i] = g[HydroFrame<D>::kGAm];
}

// Sends nc per-particle fields f[0..nc) of the owned particles to their halo ghosts and sets the
// mirror ghosts from their sources, component c multiplied by sign(c, reflected axes).
template <int D>
template <class Sign>
PetscErrorCode HydroFrame<D>::send_to_ghosts(std::vector<double> *f, int nc, Sign &&sign) {
  PetscFunctionBeginUser;
  PetscCall(halo_.exchange(
      nc, [&](int i, const double *, double *out) { for (int c = 0; c < nc; ++c) out[c] = f[c][frame_of_[i]]; },
      recv_));
  const int ng = halo_.n_ghost();
  for (int g = 0; g < ng; ++g)
    for (int c = 0; c < nc; ++c) f[c][frame_of_[n_own_ + g]] = recv_[static_cast<size_t>(nc) * g + c];
  const int n_src = n_own_ + ng;
  for (size_t q = 0; q < mirror_source_.size(); ++q) {
    const int k = frame_of_[n_src + static_cast<int>(q)], s = frame_of_[mirror_source_[q]];
    for (int c = 0; c < nc; ++c) f[c][k] = sign(c, mirror_axes_[q]) * f[c][s];
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

// Sends the compression directions of owned particles to their ghosts (directional viscosity).
template <int D> PetscErrorCode HydroFrame<D>::exchange_normals() {
  PetscFunctionBeginUser;
  PetscCall(send_to_ghosts(fn1_, D, [](int a, int axes) { return (axes >> a & 1) ? -1.0 : 1.0; }));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// -sph_gradient corrected: L_i = M_i^-1 for the owned particles, sent to their ghosts (mirror images
// get S L S with S the reflection). Where the neighbourhood is one-sided (free surfaces, edges of a
// ring, an isolated particle) M is anisotropic or near-singular and the correction would amplify the
// pressure force of a few neighbours: with iso = lambda_min(M) / mean eigenvalue (1 on a lattice),
// L = I + w (M^-1 - I), w = 1 for iso >= a (-sph_gradient_isotropy), 0 for iso <= a/2, linear between.
template <int D> PetscErrorCode GradientPass<D>::finish_correction() {
  PetscFunctionBeginUser;
  constexpr int DD = D * D;
  for (int e = 0; e < DD; ++e) f_.fL_[e].assign(f_.n_raw_, 0.0);
  for (int i = 0; i < f_.n_own_; ++i) {
    const int k = f_.frame_of_[i];
    double M[DD], L[DD];
    for (int a = 0; a < D; ++a) // moment_pairs fills the upper triangle
      for (int b = 0; b < D; ++b) M[a * D + b] = f_.gM_[std::min(a, b) * D + std::max(a, b)][k];
    const double wgt = isotropy_weight<D>(M, cfg_.gradient_isotropy);
    const bool ok = wgt > 0 && invert_matrix(D, M, L);
    for (int e = 0; e < DD; ++e) {
      const double I = (e % (D + 1) == 0) ? 1.0 : 0.0;
      L[e] = ok ? I + wgt * (L[e] - I) : I;
    }
    for (int e = 0; e < DD; ++e) f_.fL_[e][k] = L[e];
  }
  PetscCall(f_.send_to_ghosts(f_.fL_, DD, [](int e, int axes) { // S L S
    return ((axes >> (e / D) & 1) ? -1.0 : 1.0) * ((axes >> (e % D) & 1) ? -1.0 : 1.0);
  }));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// The owned particles of `in` as the first entries of the raw list (positions wrapped to the images
// nearest this subdomain) with their extras; the overhang beyond the subdomain and, on first use,
// the halo bound (collective).
template <int D> PetscErrorCode HydroFrame<D>::load_owned(const HydroState &in) {
  PetscFunctionBeginUser;
  n_in_ = in.n;
  if (!in.active) selected_ = false, own_idx_.clear();
  n_own_ = selected_ ? static_cast<int>(own_idx_.size()) : in.n;
  raw_x_.resize(static_cast<size_t>(D) * n_own_), raw_v_.resize(static_cast<size_t>(D) * n_own_);
  raw_m_.resize(n_own_), raw_u_.resize(n_own_), raw_H_.resize(n_own_);
  // Per-particle extras travelling with the ghosts: alpha, [alpha_D], [previous acceleration], [active].
  n_extra_ = 1, extra_alphaD_ = -1, extra_accel_ = -1, extra_pv_ = -1, extra_active_ = -1;
  if (in.alpha_diff) extra_alphaD_ = n_extra_++;
  if (in.accel_prev) extra_accel_ = n_extra_, n_extra_ += D;
  if (in.particle_v) extra_pv_ = n_extra_, n_extra_ += D;
  if (in.active) extra_active_ = n_extra_++;
  raw_extra_.resize(static_cast<size_t>(n_extra_) * n_own_);
  for (int q = 0; q < n_own_; ++q) {
    const int i = owned_index(q);
    for (int a = 0; a < D; ++a) raw_x_[D * q + a] = in.x[D * i + a], raw_v_[D * q + a] = in.v[D * i + a];
    raw_m_[q] = in.m[i], raw_u_[q] = in.u[i], raw_H_[q] = in.H[i];
    if (in.active && in.since && !in.active[i]) // an inactive particle's support radius, predicted
      raw_H_[q] *= std::exp(predicted_log_H<D>(stored_->div_v[i] * in.since[i]));
    double *ex = &raw_extra_[static_cast<size_t>(n_extra_) * q];
    ex[0] = in.alpha ? in.alpha[i] : cfg_.av_alpha;
    if (extra_alphaD_ >= 0) ex[extra_alphaD_] = in.alpha_diff[i];
    if (extra_accel_ >= 0)
      for (int a = 0; a < D; ++a) ex[extra_accel_ + a] = in.accel_prev[D * i + a];
    if (extra_pv_ >= 0)
      for (int a = 0; a < D; ++a) ex[extra_pv_ + a] = in.particle_v[D * i + a];
    if (extra_active_ >= 0) ex[extra_active_] = in.active[i] ? 1.0 : 0.0;
    wrap(&raw_x_[static_cast<size_t>(D) * q]);
  }
  if (dom_.size > 1) {
    double over = 0;
    for (int i = 0; i < n_own_; ++i)
      for (int a = 0; a < D; ++a) {
        const double xa = raw_x_[static_cast<size_t>(D) * i + a];
        over = std::max(over, std::max(dom_.lo[a] - xa, xa - dom_.hi[a]));
      }
    PetscCallMPI(MPI_Allreduce(&over, &overhang_, 1, MPI_DOUBLE, MPI_MAX, dom_.comm));
  }
  if (r_cut_ <= 0) {
    double local_hmax = 0;
    for (int i = 0; i < n_own_; ++i) local_hmax = std::max(local_hmax, raw_H_[i]);
    PetscCallMPI(MPI_Allreduce(&local_hmax, &r_cut_, 1, MPI_DOUBLE, MPI_MAX, dom_.comm));
    r_cut_ *= 1.1;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Block time steps: the owned particles that can be in a pair with an active particle of any rank
/// (own_idx_, sph/active_region.hpp; load_owned then takes only those). An active particle reaches
/// 1.25 times its guessed support radius (full: the halo depth, after one outgrew its reach).
template <int D> PetscErrorCode HydroFrame<D>::select_near_active(const HydroState &in, bool full) {
  PetscFunctionBeginUser;
  // Each support radius as it may be in this evaluation: an inactive one predicted (load_owned), bounded
  // here without the exponential (e^x <= 1 + 1.11 x for 0 <= x <= 0.2).
  std::vector<double> &Hb = select_H_;
  Hb.resize(in.n);
  for (int i = 0; i < in.n; ++i) {
    const double x = in.active[i] || !since_ ? 0.0 : predicted_log_H<D>(stored_->div_v[i] * since_[i]);
    Hb[i] = x > 0 ? in.H[i] * (1.0 + 1.11 * x) : in.H[i];
  }
  PetscCall(region_.select(dom_.comm, box_, D, in.n, in.x, Hb.data(), in.active, full ? 0.0 : 1.25, halo_depth(),
                           &own_idx_));
  if (frame_everything_) { // (-test_block_frame)
    own_idx_.resize(in.n);
    for (int i = 0; i < in.n; ++i) own_idx_[i] = i;
  }
  selected_ = true;
  PetscFunctionReturn(PETSC_SUCCESS);
}


/// Whether an active particle's converged support radius exceeds the reach it was selected for: the
/// frame may then lack some of its partners (collective).
template <int D> PetscErrorCode HydroFrame<D>::active_outgrew(bool *outgrew) {
  PetscFunctionBeginUser;
  int out = 0;
  for (int c = 0; c < static_cast<int>(cell_owned_.size()); ++c)
    for (int k = cell_start_[c]; k < cell_start_[c] + cell_owned_[c]; ++k)
      out |= fact_[k] && fH_[k] > region_.reach_of(owned_index(raw_of_[k]));
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &out, 1, MPI_INT, MPI_MAX, dom_.comm));
  *outgrew = out;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/// Equation of state and switch factors of the owned particles. SSPH: P = (gamma-1) rho u; DISPH:
/// P = (gamma-1) q (METHODS §3b). The sound speed is c = sqrt(gamma P / rho) in both (isothermal:
/// c = sqrt(P / rho), u held fixed).
template <int D> void DensityPass<D>::equation_of_state() {
  const double g = cfg_.gamma, gc = cfg_.isothermal ? 1.0 : cfg_.gamma;
  const bool disph = cfg_.formulation == Formulation::DISPH;
  const bool balsara = switch_module(cfg_.av_switch).balsara;
  const double gk = kernel_info(cfg_.kernel).gamma_K[D - 1];
  for (int c = 0; c < static_cast<int>(f_.cell_owned_.size()); ++c)
    for (int k = f_.cell_start_[c]; k < f_.cell_start_[c] + f_.cell_owned_[c]; ++k) {
      f_.fP_[k] = disph ? FormulationEq<true>::pressure(g, f_.frho_[k], f_.fq_[k], f_.fu_[k])
                     : FormulationEq<false>::pressure(g, f_.frho_[k], f_.fq_[k], f_.fu_[k]);
      f_.fc_[k] = std::sqrt(gc * std::max(f_.fP_[k], 0.0) / f_.frho_[k]);
      if (balsara) { // Balsara (1995), METHODS §4.3, h = H / gamma_K (Dehnen-Aly)
        const double h = f_.fH_[k] / gk;
        const double ad = std::fabs(f_.fdiv_[k]);
        const double den = ad + f_.fcurl_[k] + cfg_.balsara_epsilon * f_.fc_[k] / h;
        f_.fbalsara_[k] = den > 0 ? ad / den : 0.0;
      }
    }
}

template <int D> void ForcePass<D>::regularise_pass() {
  const int nr = f_.n_raw_;
  const double qc = cfg_.regularise_range, Q = zero_mean_range(D, qc), kappa = cfg_.regularise_strength;
  const double V2 = cfg_.regularise_speed * cfg_.regularise_speed;
  const std::vector<double> &s = f_.fspc_; // the force pass's mean spacings
  std::vector<double> w(nr);
  for (int k = 0; k < nr; ++k) w[k] = V2 > 0 ? V2 / f_.frho_[k] : f_.fP_[k] / (f_.frho_[k] * f_.frho_[k]);
  for (int i = 0; i < nr; ++i) // each pair once: both particles
    for (int l = f_.nbr_start_[i]; l < f_.nbr_start_[i + 1]; ++l) {
      const int j = f_.nbr_list_[l];
      double dx[3] = {0, 0, 0}, r2 = 0, vr = 0;
      for (int a = 0; a < D; ++a) dx[a] = f_.fx_[a][i] - f_.fx_[a][j], r2 += dx[a] * dx[a];
      const double sbar = 0.5 * (s[i] + s[j]), r = std::sqrt(r2);
      if (!(r < Q * sbar) || r <= 0) continue;
      const double g = kappa * (w[i] + w[j]) * zero_mean_profile(r / sbar, qc, Q) / (sbar * r); // times x_ij
      for (int a = 0; a < D; ++a) vr += (f_.fv_[a][i] - f_.fv_[a][j]) * dx[a];
      for (int a = 0; a < D; ++a) f_.facc_[a][i] += f_.fm_[j] * g * dx[a], f_.facc_[a][j] -= f_.fm_[i] * g * dx[a];
      f_.fdudt_[i] -= 0.5 * f_.fm_[j] * g * vr, f_.fdudt_[j] -= 0.5 * f_.fm_[i] * g * vr;
    }
}

template <int D> void Hydro<D>::kernel_sums(std::vector<double> &out, bool fields) const {
  const int nr = f_.n_raw_, S = fields ? D + D + D * D : D; // g, then grad u, then grad v (row a: d v_a / dx)
  std::vector<double> acc(static_cast<size_t>(S) * nr, 0.0);
  dispatch_kernel<D>(cfg_.kernel, [&](auto tag) {
    using K = typename decltype(tag)::type;
    const typename HydroFrame<D>::PairFrame pf = f_.pair_frame();
    for (int i = 0; i < nr; ++i) // each pair once: both particles' sums
      for (int l = f_.nbr_start_[i]; l < f_.nbr_start_[i + 1]; ++l) {
        const int j = f_.nbr_list_[l];
        const auto k = HydroFrame<D>::template pair_kernel<K>(pf, i, j);
        const double dx[3] = {k.dx0, k.dx1, k.dx2};
        // V_j grad_i W(H_i) and V_i grad_j W(H_j) = -V_i W'(H_j) x_ij / r
        const double ci = f_.fm_[j] / f_.frho_[j] * k.wi * k.rinv, cj = -f_.fm_[i] / f_.frho_[i] * k.wj * k.rinv;
        double *gi = &acc[static_cast<size_t>(S) * i], *gj = &acc[static_cast<size_t>(S) * j];
        for (int a = 0; a < D; ++a) gi[a] += ci * dx[a], gj[a] += cj * dx[a];
        if (!fields) continue;
        const double du = f_.fu_[j] - f_.fu_[i];
        for (int a = 0; a < D; ++a) gi[D + a] += ci * du * dx[a], gj[D + a] -= cj * du * dx[a];
        for (int c = 0; c < D; ++c) {
          const double dv = f_.fv_[c][j] - f_.fv_[c][i];
          for (int a = 0; a < D; ++a) gi[2 * D + D * c + a] += ci * dv * dx[a], gj[2 * D + D * c + a] -= cj * dv * dx[a];
        }
      }
  });
  out.assign(static_cast<size_t>(S) * f_.n_in_, 0.0);
  for (int q = 0; q < f_.n_own_; ++q)
    std::copy_n(&acc[static_cast<size_t>(S) * f_.frame_of_[q]], S, &out[static_cast<size_t>(S) * f_.owned_index(q)]);
}

template <int D> PetscErrorCode Hydro<D>::neighbour_min(const double *value, double *out) {
  PetscFunctionBeginUser;
  std::vector<double> &v = nmin_v_, &m = nmin_m_;
  v.assign(f_.n_raw_, kInf), m.assign(f_.n_raw_, kInf);
  for (int q = 0; q < f_.n_own_; ++q) v[f_.frame_of_[q]] = value[f_.owned_index(q)];
  PetscCall(f_.send_to_ghosts(&v, 1, [](int, int) { return 1.0; }));
  for (int i = 0; i < f_.n_raw_; ++i) // each listed pair once: both particles
    for (int l = f_.nbr_start_[i]; l < f_.nbr_start_[i + 1]; ++l) {
      const int j = f_.nbr_list_[l];
      m[i] = std::min(m[i], v[j]), m[j] = std::min(m[j], v[i]);
    }
  std::fill(out, out + f_.n_in_, kInf); // (outside the frame: no active partner)
  for (int q = 0; q < f_.n_own_; ++q) out[f_.owned_index(q)] = m[f_.frame_of_[q]];
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> void Hydro<D>::e0_errors(std::vector<double> &e0) const {
  std::vector<double> g;
  kernel_sums(g, false);
  e0.assign(f_.n_in_, 0.0);
  for (int q = 0; q < f_.n_own_; ++q) {
    const int i = f_.owned_index(q);
    double s = 0;
    for (int a = 0; a < D; ++a) s += g[D * i + a] * g[D * i + a];
    e0[i] = f_.fH_[f_.frame_of_[q]] * std::sqrt(s);
  }
}

/// The derived fields of frame particle k into the owned index i of out (and its support radius into H).
template <int D> void Hydro<D>::write_owned(int k, int i, const HydroOutput &out, double *H) const {
  H[i] = f_.fH_[k];
  if (out.rho) out.rho[i] = f_.frho_[k];
  if (out.P) out.P[i] = f_.fP_[k];
  if (out.c) out.c[i] = f_.fc_[k];
  if (out.gradh) out.gradh[i] = f_.fgradh_[k];
  if (out.div_v) out.div_v[i] = f_.fdiv_[k];
  if (out.curl_v) out.curl_v[i] = f_.fcurl_[k];
  if (out.v_signal) out.v_signal[i] = f_.fvsig_[k];
  if (out.balsara) out.balsara[i] = f_.fbalsara_[k];
  if (out.neighbours) out.neighbours[i] = f_.fngb_[k];
  if (out.energy_density && cfg_.formulation == Formulation::DISPH) out.energy_density[i] = f_.fq_[k];
}

/// An evaluation's results in owned order, each particle's own step bound, the time-step bounds and
/// statistics (collective).
template <int D> PetscErrorCode Hydro<D>::finish_evaluation(const HydroState &in, HydroOutput &out) {
  PetscFunctionBeginUser;
  const double gk = kernel_info(cfg_.kernel).gamma_K[D - 1];
  // Results in owned order; time step and statistics.
  // Time-step bounds (METHODS §4.8): signal-velocity CFL, energy (u may fall by at most a fraction
  // C_u per step, essential for DISPH) and force C_a sqrt(h / |a|).
  double dt_local = kInf, dt_u = kInf, dt_a = kInf, ngb[3] = {0, kInf, 0}, hmax = 0;
  for (int &w : f_.stats_.dt_argmin) w = -1;
  for (int q = 0; q < f_.n_own_; ++q) {
    const int k = f_.frame_of_[q], i = f_.owned_index(q);
    for (int a = 0; a < D; ++a) out.accel[D * i + a] = f_.facc_[a][k];
    if (cfg_.isothermal) f_.fdudt_[k] = 0.0;
    out.dudt[i] = f_.fdudt_[k];
    // An inactive particle (block time steps) keeps its last evaluation's fields and bounds.
    const bool bounds = !in.active || in.active[i];
    if (bounds) write_owned(k, i, out, in.H);
    double own = kInf; // this particle's bound: the smallest of its criteria
    if (bounds && f_.fvsig_[k] > 0) {
      const double d = 2.0 * cfg_.cfl * f_.fH_[k] / f_.fvsig_[k];
      own = std::min(own, d);
      if (d < dt_local) dt_local = d, f_.stats_.dt_argmin[0] = i;
    }
    if (bounds && cfg_.cfl_energy > 0 && f_.fdudt_[k] < 0) {
      const double d = cfg_.cfl_energy * f_.fu_[k] / -f_.fdudt_[k];
      own = std::min(own, d);
      if (d < dt_u) dt_u = d, f_.stats_.dt_argmin[1] = i;
    }
    if (bounds && cfg_.cfl_force > 0) {
      double a2 = 0;
      for (int a = 0; a < D; ++a) a2 += f_.facc_[a][k] * f_.facc_[a][k];
      if (a2 > 0) {
        const double d = cfg_.cfl_force * std::sqrt(f_.fH_[k] / gk / std::sqrt(a2));
        own = std::min(own, d);
        if (d < dt_a) dt_a = d, f_.stats_.dt_argmin[2] = i;
      }
    }
    if (out.dt_particle && bounds) out.dt_particle[i] = own;
    ngb[0] += f_.fngb_[k];
    ngb[1] = std::min(ngb[1], f_.fngb_[k]);
    ngb[2] = std::max(ngb[2], f_.fngb_[k]);
    hmax = std::max(hmax, f_.fH_[k]);
  }
  if (in.active) // (the particles left out of the frame too)
    for (int i = 0; i < in.n; ++i) hmax = std::max(hmax, in.H[i]);
  f_.stored_ = nullptr, f_.since_ = nullptr;
  double red_min[5] = {dt_local, ngb[1], -ngb[2], dt_u, dt_a}, gmin[5];
  double red_sum[2] = {ngb[0], static_cast<double>(f_.n_own_)}, gsum[2];
  PetscCallMPI(MPI_Allreduce(red_min, gmin, 5, MPI_DOUBLE, MPI_MIN, f_.dom_.comm));
  PetscCallMPI(MPI_Allreduce(red_sum, gsum, 2, MPI_DOUBLE, MPI_SUM, f_.dom_.comm));
  PetscCallMPI(MPI_Allreduce(&hmax, &f_.stats_.H_max, 1, MPI_DOUBLE, MPI_MAX, f_.dom_.comm));
  f_.stats_.dt_local_min[0] = dt_local, f_.stats_.dt_local_min[1] = dt_u, f_.stats_.dt_local_min[2] = dt_a;
  f_.stats_.dt_cfl = gmin[0];
  f_.stats_.dt_energy = gmin[3];
  f_.stats_.dt_force = gmin[4];
  f_.stats_.neighbours_min = gmin[1];
  f_.stats_.neighbours_max = -gmin[2];
  f_.stats_.neighbours_mean = gsum[1] > 0 ? gsum[0] / gsum[1] : 0;
  f_.stats_.r_cut = f_.r_cut_;
  f_.stats_.bytes_halo = f_.halo_.bytes_sent();
  // Next evaluation's halo: 10% above the largest support radius (it is enlarged on demand).
  f_.r_cut_ = 1.1 * f_.stats_.H_max;
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode Hydro<D>::evaluate(const HydroState &in, HydroOutput &out) {
  PetscFunctionBeginUser;
  const bool vnr = cfg_.av_type == AVType::VNR;
  f_.need_gradients_ =
      viscosity_module(cfg_.av_type).gradients || switch_module(cfg_.av_switch).gradients || cfg_.av_reconstruct ||
      conduction_module(cfg_.ac_type).gradients;
  const bool corrected = cfg_.gradient != GradientType::Kernel;
  bool full = false; // block time steps: every active particle reaches the halo depth
  f_.selected_ = false;
  if (in.active) { // block time steps: what it supports (the driver refuses the rest up front), the
                   // inactive particles' stored fields, and the frame's particles
    PetscCheck(!f_.need_gradients_ && !corrected && !in.particle_v && !in.accel_prev &&
                   cfg_.regularise != Regularise::ZeroMean && out.rho && out.gradh && out.div_v && out.curl_v &&
                   out.neighbours && (cfg_.formulation != Formulation::DISPH || out.energy_density),
               f_.dom_.comm, PETSC_ERR_SUP, "an active-subset evaluation without the gradient pass and stored fields");
    f_.stored_ = &out, f_.since_ = in.since;
    PetscCall(f_.select_near_active(in, full));
  }
  PetscCall(f_.load_owned(in));
  f_.stats_.halo_retries = 0;
  f_.stats_.density_candidates = 0;
  const double width = f_.dom_.min_width();
  for (bool first = true;; first = false) {
    // Ghost depth must fit the narrowest decomposed subdomain (or the box, for a single periodic rank).
    const double limit = width;
    PetscCheck(
        f_.halo_depth() <= limit * (1 + 1e-12), f_.dom_.comm, PETSC_ERR_USER,
        "the kernel support grew to %.4g; with the migration f_.skin (-halo_skin %g of it) the halo is %.4g "
        "deep, more than the narrowest subdomain (%.4g) can hold: use fewer ranks, a smaller -halo_skin "
        "or bound the support with -sph_h_max",
        f_.r_cut_ / 1.1, cfg_.halo_skin, f_.halo_depth(), limit);
    if (in.active && !first) { // again, at the deeper halo or the full reach
      PetscCall(f_.select_near_active(in, full));
      PetscCall(f_.load_owned(in));
    }
    f_.n_raw_ = f_.n_own_;
    f_.raw_x_.resize(static_cast<size_t>(D) * f_.n_own_), f_.raw_v_.resize(static_cast<size_t>(D) * f_.n_own_);
    f_.raw_m_.resize(f_.n_own_), f_.raw_u_.resize(f_.n_own_), f_.raw_H_.resize(f_.n_own_);
    f_.raw_extra_.resize(static_cast<size_t>(f_.n_extra_) * f_.n_own_);
    PetscCall(f_.build_frame(in));
    double need = 0, gneed;
    PetscCall(dispatch_kernel<D>(cfg_.kernel, [&](auto tag) {
      using K = typename decltype(tag)::type;
      return density_.template density_pass<K>(&need);
    }));
    PetscCallMPI(MPI_Allreduce(&need, &gneed, 1, MPI_DOUBLE, MPI_MAX, f_.dom_.comm));
    if (gneed <= 0 && in.active && !full) { // again with every possible partner
      PetscCall(f_.active_outgrew(&full));
      if (full) continue;
    }
    if (gneed <= 0) break;
    const double grown = std::min(std::max(gneed, 1.3 * f_.r_cut_), limit / (1.0 + f_.skin_fraction()));
    // At the bound the loop cannot make progress: say why instead of retrying to the count.
    PetscCheck(
        grown > f_.r_cut_ * (1 + 1e-12), f_.dom_.comm, PETSC_ERR_USER,
        "a kernel support outgrew %.4g, the most the narrowest subdomain (%.4g wide; the periodic box on "
        "one rank) can hold: raise -scene_resolution, lower -sph_eta, use fewer ranks or bound it with "
        "-sph_h_max",
        f_.r_cut_, limit);
    f_.r_cut_ = grown;
    ++f_.stats_.halo_retries;
    PetscCheck(f_.stats_.halo_retries < 20, f_.dom_.comm, PETSC_ERR_CONV_FAILED,
               "smoothing lengths did not converge within the halo after 20 enlargements");
  }

  density_.equation_of_state();
  PetscCall(f_.exchange_derived());
  if (f_.need_gradients_ || corrected) {
    dispatch_kernel<D>(cfg_.kernel, [&](auto tag) {
      using K = typename decltype(tag)::type;
      gradient_.template gradient_pass<K>();
    });
    if (vnr) f_.fQ_.assign(f_.n_raw_, 0.0);
    if (cfg_.av_reconstruct)
      for (auto &f : f_.fGs_) f.assign(f_.n_raw_, 0.0);
    if (f_.need_gradients_)
      for (int i = 0; i < f_.n_own_; ++i) gradient_.finish_gradients(f_.frame_of_[i], out, i);
    if (vnr) PetscCall(f_.send_to_ghosts(&f_.fQ_, 1, [](int, int) { return 1.0; }));
    if (cfg_.av_reconstruct) { // a mirror image's gradient is S G S: component (a, b) flips with s_a s_b
      int ca[D * (D + 1) / 2], cb[D * (D + 1) / 2], n = 0;
      for (int a = 0; a < D; ++a)
        for (int b = a; b < D; ++b) ca[n] = a, cb[n] = b, ++n;
      PetscCall(f_.send_to_ghosts(f_.fGs_, n, [&](int c, int axes) {
        return ((axes >> ca[c] & 1) ^ (axes >> cb[c] & 1)) ? -1.0 : 1.0;
      }));
    }
    // Both particles' compression axes enter every pair (ghosts included), with or without the
    // torque correction.
    if (cfg_.av_switch == AVSwitch::Compression && cfg_.av_directional) PetscCall(f_.exchange_normals());
    if (corrected) PetscCall(gradient_.finish_correction());
  }
  dispatch_kernel<D>(cfg_.kernel, [&](auto tag) {
    using K = typename decltype(tag)::type;
    force_.template force_pass<K>();
  });
  if (cfg_.regularise == Regularise::ZeroMean) force_.regularise_pass();

  PetscCall(finish_evaluation(in, out));
  PetscFunctionReturn(PETSC_SUCCESS);
}


// --- Imaeda-Inutsuka operator ---------------------------------------------------------------------

template <int D> PetscErrorCode Hydro<D>::ii_to_frame(const double *owned, std::vector<double> &frame) {
  PetscFunctionBeginUser;
  frame.resize(f_.n_raw_);
  for (int i = 0; i < f_.n_own_; ++i) frame[f_.frame_of_[i]] = owned[i];
  PetscCall(f_.halo_.exchange(1, [&](int i, const double *, double *out) { out[0] = owned[i]; }, f_.recv_));
  const int ng = f_.halo_.n_ghost();
  for (int g = 0; g < ng; ++g) frame[f_.frame_of_[f_.n_own_ + g]] = f_.recv_[g];
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode Hydro<D>::ii_setup(const HydroState &in) {
  PetscFunctionBeginUser;
  PetscCall(f_.load_owned(in)); // level 1 positions x0 + dt V: their own overhang
  PetscCall(f_.build_frame(in));
  PetscCheck(f_.mirror_source_.empty(), f_.dom_.comm, PETSC_ERR_SUP,
             "-velocity_separation ii: reflecting (mirror) walls are not supported");
  // Pairs within Hbar_ij from the half-stencil lists at radius max(H_i, H_j) (>= Hbar_ij).
  f_.lists_at_support();
  f_.lists_final_ = false; // the next evaluation builds its own
  ii_i_.clear(), ii_j_.clear(), ii_a_.clear();
  ii_w0_.resize(f_.n_raw_);
  std::vector<double> rt(f_.n_raw_, 0.0);
  dispatch_kernel<D>(cfg_.kernel, [&](auto tag) {
    using K = typename decltype(tag)::type;
    for (int k = 0; k < f_.n_raw_; ++k) ii_w0_[k] = K::C / ipow<D>(f_.fH_[k]) * K::w(0.0);
    for (int i = 0; i < f_.n_raw_; ++i)
      for (int l = f_.nbr_start_[i]; l < f_.nbr_start_[i + 1]; ++l) {
        const int j = f_.nbr_list_[l];
        double r2 = 0;
        for (int a = 0; a < D; ++a) r2 += (f_.fx_[a][i] - f_.fx_[a][j]) * (f_.fx_[a][i] - f_.fx_[a][j]);
        const double Hb = 0.5 * (f_.fH_[i] + f_.fH_[j]);
        if (!(r2 < Hb * Hb)) continue;
        const double A = K::C / ipow<D>(Hb) * K::w(std::sqrt(r2) / Hb);
        ii_i_.push_back(i), ii_j_.push_back(j), ii_a_.push_back(A);
        rt[i] += f_.fm_[j] * A, rt[j] += f_.fm_[i] * A;
      }
  });
  std::vector<double> own(f_.n_own_);
  for (int i = 0; i < f_.n_own_; ++i) {
    const int k = f_.frame_of_[i];
    own[i] = rt[k] + f_.fm_[k] * ii_w0_[k];
  }
  PetscCall(ii_to_frame(own.data(), ii_rt_));
  ii_w_.resize(f_.n_own_);
  for (int i = 0; i < f_.n_own_; ++i) ii_w_[i] = f_.raw_m_[i] / own[i];
  for (int i = 0; i < f_.n_own_; ++i) own[i] = ii_w_[i] / (own[i] * own[i]);
  PetscCall(ii_to_frame(own.data(), ii_g_));
  long long n = f_.n_own_, offset = 0;
  PetscCallMPI(MPI_Exscan(&n, &offset, 1, MPI_LONG_LONG, MPI_SUM, f_.dom_.comm));
  if (f_.dom_.rank == 0) offset = 0;
  for (int i = 0; i < f_.n_own_; ++i) own[i] = static_cast<double>(offset + i);
  PetscCall(ii_to_frame(own.data(), ii_gid_));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode Hydro<D>::ii_S(const double *v, double *y) {
  PetscFunctionBeginUser;
  PetscCall(ii_to_frame(v, ii_fa_));
  ii_fb_.assign(f_.n_raw_, 0.0);
  const size_t np = ii_a_.size();
  for (size_t p = 0; p < np; ++p) {
    const int i = ii_i_[p], j = ii_j_[p];
    ii_fb_[i] += f_.fm_[j] * ii_a_[p] * ii_fa_[j];
    ii_fb_[j] += f_.fm_[i] * ii_a_[p] * ii_fa_[i];
  }
  for (int i = 0; i < f_.n_own_; ++i) {
    const int k = f_.frame_of_[i];
    y[i] = (ii_fb_[k] + f_.fm_[k] * ii_w0_[k] * ii_fa_[k]) / ii_rt_[k];
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode Hydro<D>::ii_ST(const double *z, double *y) {
  PetscFunctionBeginUser;
  ii_tmp_.resize(f_.n_own_);
  for (int i = 0; i < f_.n_own_; ++i) ii_tmp_[i] = z[i] / ii_rt_[f_.frame_of_[i]];
  PetscCall(ii_to_frame(ii_tmp_.data(), ii_fa_)); // t = z / rho~
  ii_fb_.assign(f_.n_raw_, 0.0);
  const size_t np = ii_a_.size();
  for (size_t p = 0; p < np; ++p) {
    const int i = ii_i_[p], j = ii_j_[p];
    ii_fb_[i] += ii_a_[p] * ii_fa_[j];
    ii_fb_[j] += ii_a_[p] * ii_fa_[i];
  }
  for (int i = 0; i < f_.n_own_; ++i) {
    const int k = f_.frame_of_[i];
    y[i] = f_.fm_[k] * (ii_fb_[k] + ii_w0_[k] * ii_fa_[k]);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode Hydro<D>::ii_normal(const double *v, double *y, double lambda, const double *lam) {
  PetscFunctionBeginUser;
  std::vector<double> &s = ii_s_; // a member: this runs in every Krylov iteration
  s.resize(f_.n_own_);
  PetscCall(ii_S(v, s.data()));
  for (int i = 0; i < f_.n_own_; ++i) s[i] *= ii_w_[i];
  PetscCall(ii_ST(s.data(), y));
  if (lam)
    for (int i = 0; i < f_.n_own_; ++i) y[i] += lam[i] * ii_w_[i] * v[i];
  else
    for (int i = 0; i < f_.n_own_; ++i) y[i] += lambda * ii_w_[i] * v[i];
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> void Hydro<D>::ii_normal_diagonal(double lambda, double *d, const double *lam) const {
  std::vector<double> acc(f_.n_raw_, 0.0);
  const size_t np = ii_a_.size();
  for (size_t p = 0; p < np; ++p) { // sum_k S_ki^2 w_k = m_i^2 sum_k A_ik^2 w_k / rho~_k^2
    const int i = ii_i_[p], j = ii_j_[p];
    const double a2 = ii_a_[p] * ii_a_[p];
    acc[i] += a2 * ii_g_[j], acc[j] += a2 * ii_g_[i];
  }
  for (int i = 0; i < f_.n_own_; ++i) {
    const int k = f_.frame_of_[i];
    d[i] = f_.fm_[k] * f_.fm_[k] * (acc[k] + ii_w0_[k] * ii_w0_[k] * ii_g_[k]) + (lam ? lam[i] : lambda) * ii_w_[i];
  }
}

template <int D>
PetscErrorCode Hydro<D>::ii_assemble(MPI_Comm comm, Mat *S, int dof, double shift, const double *shifts) const {
  PetscFunctionBeginUser;
  std::vector<PetscInt> dnz(f_.n_own_, 1), onz(f_.n_own_, 0);
  long long n = f_.n_own_, offset = 0;
  PetscCallMPI(MPI_Exscan(&n, &offset, 1, MPI_LONG_LONG, MPI_SUM, comm));
  if (f_.dom_.rank == 0) offset = 0;
  auto local = [&](int k) {
    const long long g = static_cast<long long>(ii_gid_[k]);
    return g >= offset && g < offset + f_.n_own_;
  };
  const size_t np = ii_a_.size();
  for (size_t p = 0; p < np; ++p) {
    const int i = ii_i_[p], j = ii_j_[p];
    if (ii_owned(i)) ++(local(j) ? dnz : onz)[f_.raw_of_[i]];
    if (ii_owned(j)) ++(local(i) ? dnz : onz)[f_.raw_of_[j]];
  }
  std::vector<PetscInt> dn(static_cast<size_t>(dof) * f_.n_own_), on(static_cast<size_t>(dof) * f_.n_own_);
  for (int i = 0; i < f_.n_own_; ++i)
    for (int a = 0; a < dof; ++a)
      dn[dof * i + a] = std::min<PetscInt>(dnz[i], f_.n_own_), on[dof * i + a] = onz[i];
  const PetscInt nl = static_cast<PetscInt>(dof) * f_.n_own_;
  PetscCall(MatCreateAIJ(comm, nl, nl, PETSC_DETERMINE, PETSC_DETERMINE, 0, dn.data(), 0, on.data(), S));
  PetscCall(MatSetOption(*S, MAT_NEW_NONZERO_ALLOCATION_ERR, PETSC_FALSE));
  auto add = [&](long long gi, long long gj, double val) -> PetscErrorCode {
    PetscFunctionBeginUser;
    for (int a = 0; a < dof; ++a) {
      const PetscInt r = static_cast<PetscInt>(dof * gi + a), c = static_cast<PetscInt>(dof * gj + a);
      PetscCall(MatSetValues(*S, 1, &r, 1, &c, &val, ADD_VALUES));
    }
    PetscFunctionReturn(PETSC_SUCCESS);
  };
  for (int i = 0; i < f_.n_own_; ++i) {
    const int k = f_.frame_of_[i];
    PetscCall(add(offset + i, offset + i, f_.fm_[k] * ii_w0_[k] / ii_rt_[k] + (shifts ? shifts[i] : shift)));
  }
  for (size_t p = 0; p < np; ++p) {
    const int i = ii_i_[p], j = ii_j_[p];
    const long long gi = static_cast<long long>(ii_gid_[i]), gj = static_cast<long long>(ii_gid_[j]);
    if (ii_owned(i)) PetscCall(add(gi, gj, f_.fm_[j] * ii_a_[p] / ii_rt_[i]));
    if (ii_owned(j)) PetscCall(add(gj, gi, f_.fm_[i] * ii_a_[p] / ii_rt_[j]));
  }
  PetscCall(MatAssemblyBegin(*S, MAT_FINAL_ASSEMBLY));
  PetscCall(MatAssemblyEnd(*S, MAT_FINAL_ASSEMBLY));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace sph
