#include "sph/hydro.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "sph/log.hpp"

namespace sph {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
template <int D> inline double ipow(double x) {
  if constexpr (D == 1) return x;
  else if constexpr (D == 2) return x * x;
  else return x * x * x;
}
} // namespace

template <int D>
Hydro<D>::Hydro(const Config &cfg, const Box &box, Domain &domain) : cfg_(cfg), box_(box), dom_(domain) {}

template <int D> void Hydro<D>::wrap(double *x) const {
  for (int a = 0; a < D; ++a) {
    if (!box_.periodic(a)) continue;
    const double L = box_.length[a];
    double y = x[a] - box_.lo[a];
    if (y < 0 || y >= L) {
      y = std::fmod(y, L);
      if (y < 0) y += L;
      if (y >= L) y = 0;
      x[a] = box_.lo[a] + y;
    }
  }
}

template <int D> PetscErrorCode Hydro<D>::build_frame(const HydroState &in) {
  PetscFunctionBeginUser;
  const double r_ext = r_cut_;
  // Halo ghosts: x (shifted), v, m, u, H, alpha.
  PetscCall(PetscLogEventBegin(log_events().halo, 0, 0, 0, 0));
  PetscCall(halo_.plan(dom_, raw_x_.data(), n_own_, r_ext));
  constexpr int stride = 2 * D + 4;
  PetscCall(halo_.exchange(
      stride,
      [&](int i, const double *shift, double *out) {
        for (int a = 0; a < D; ++a) out[a] = raw_x_[D * i + a] + shift[a];
        for (int a = 0; a < D; ++a) out[D + a] = raw_v_[D * i + a];
        out[2 * D] = raw_m_[i];
        out[2 * D + 1] = raw_u_[i];
        out[2 * D + 2] = raw_H_[i];
        out[2 * D + 3] = raw_alpha_[i];
      },
      recv_));
  PetscCall(PetscLogEventEnd(log_events().halo, 0, 0, 0, 0));
  PetscCall(PetscLogEventBegin(log_events().bin, 0, 0, 0, 0));
  const int ng = halo_.n_ghost();
  n_raw_ = n_own_ + ng;
  raw_x_.resize(static_cast<size_t>(D) * n_raw_);
  raw_v_.resize(static_cast<size_t>(D) * n_raw_);
  raw_m_.resize(n_raw_), raw_u_.resize(n_raw_), raw_H_.resize(n_raw_), raw_alpha_.resize(n_raw_);
  for (int g = 0; g < ng; ++g) {
    const double *rec = &recv_[static_cast<size_t>(stride) * g];
    const int p = n_own_ + g;
    for (int a = 0; a < D; ++a) raw_x_[D * p + a] = rec[a], raw_v_[D * p + a] = rec[D + a];
    raw_m_[p] = rec[2 * D], raw_u_[p] = rec[2 * D + 1], raw_H_[p] = rec[2 * D + 2], raw_alpha_[p] = rec[2 * D + 3];
  }

  // Mirror ghosts across reflecting walls (mirrors of mirrors give the corner images).
  mirror_source_.clear();
  const int n_src = n_raw_;
  for (int a = 0; a < D; ++a) {
    if (box_.periodic(a)) continue;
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
        raw_alpha_.push_back(raw_alpha_[p]);
        for (int b = 0; b < D; ++b) raw_x_[D * q + b] = raw_x_[D * p + b], raw_v_[D * q + b] = raw_v_[D * p + b];
        raw_x_[D * q + a] = 2.0 * wall - raw_x_[D * p + a];
        raw_v_[D * q + a] = -raw_v_[D * p + a];
        mirror_source_.push_back(p < n_src ? p : mirror_source_[p - n_src]);
      }
    }
  }
  stats_.ghosts = ng;
  stats_.mirrors = n_raw_ - n_src;

  // Cell grid over the extended subdomain; edge from a low quantile of the support radii.
  std::vector<double> sample;
  const int step = std::max(1, n_own_ / 4096);
  for (int i = 0; i < n_own_; i += step) sample.push_back(raw_H_[i]);
  double Hq = r_ext;
  if (!sample.empty()) {
    const size_t q = sample.size() / 10;
    std::nth_element(sample.begin(), sample.begin() + static_cast<long>(q), sample.end());
    Hq = sample[q];
  }
  const double edge = std::min(r_ext, std::max(cfg_.cell_factor * Hq, r_ext / 3.0));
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
  // Counting sort into cells; the raw order (owned before ghosts) keeps owned particles first.
  const int nc = static_cast<int>(total);
  cell_start_.assign(nc + 1, 0);
  cell_owned_.assign(nc, 0);
  std::vector<int> &cell_of = raw_of_; // reuse as scratch before it holds the permutation
  std::vector<int> cid(n_raw_);
  for (int p = 0; p < n_raw_; ++p) {
    int c = 0, mult = 1;
    for (int a = 0; a < D; ++a) {
      int k = static_cast<int>(std::floor((raw_x_[D * p + a] - grid_lo_[a]) / cell_edge_[a]));
      k = std::min(std::max(k, 0), ncell_[a] - 1);
      c += mult * k;
      mult *= ncell_[a];
    }
    cid[p] = c;
    ++cell_start_[c + 1];
    if (p < n_own_) ++cell_owned_[c];
  }
  for (int c = 0; c < nc; ++c) cell_start_[c + 1] += cell_start_[c];
  cell_of.assign(n_raw_, 0);
  frame_of_.assign(n_raw_, 0);
  {
    std::vector<int> cursor(cell_start_.begin(), cell_start_.end() - 1);
    for (int p = 0; p < n_raw_; ++p) {
      const int k = cursor[cid[p]]++;
      cell_of[k] = p;
      frame_of_[p] = k;
    }
  }
  for (int a = 0; a < D; ++a) fx_[a].resize(n_raw_), fv_[a].resize(n_raw_), facc_[a].resize(n_raw_);
  fm_.resize(n_raw_), fu_.resize(n_raw_), fH_.resize(n_raw_), falpha_.resize(n_raw_);
  for (int k = 0; k < n_raw_; ++k) {
    const int p = raw_of_[k];
    for (int a = 0; a < D; ++a) fx_[a][k] = raw_x_[D * p + a], fv_[a][k] = raw_v_[D * p + a];
    fm_[k] = raw_m_[p], fu_[k] = raw_u_[p], fH_[k] = raw_H_[p], falpha_[k] = raw_alpha_[p];
  }
  frho_.assign(n_raw_, 0), fP_.assign(n_raw_, 0), fc_.assign(n_raw_, 0), fgradh_.assign(n_raw_, 0);
  fbalsara_.assign(n_raw_, 1), fdiv_.assign(n_raw_, 0), fcurl_.assign(n_raw_, 0), fngb_.assign(n_raw_, 0);
  PetscCall(PetscLogEventEnd(log_events().bin, 0, 0, 0, 0));
  (void)in;
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D>
template <class K>
void Hydro<D>::density_particle(int k, const int cell[3], double *need) {
  const double r_ext = r_cut_;
  const double h_cap = cfg_.h_max > 0 ? std::min(cfg_.h_max, r_ext) : r_ext;
  const double target = std::pow(K::gamma_K * cfg_.eta, D) / K::C; // sum of w(q) at convergence
  double H = std::min(fH_[k], h_cap);
  double R = std::min(r_ext, 1.2 * H);
  const double xk[3] = {fx_[0][k], D > 1 ? fx_[D > 1 ? 1 : 0][k] : 0.0, D > 2 ? fx_[D > 2 ? 2 : 0][k] : 0.0};
  double vk[3] = {0, 0, 0};
  for (int a = 0; a < D; ++a) vk[a] = fv_[a][k];

  auto gather = [&](double radius) {
    buffer_.clear();
    const double r2max = radius * radius;
    int lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
    for (int a = 0; a < D; ++a) {
      const int span = static_cast<int>(std::ceil(radius / cell_edge_[a]));
      lo[a] = std::max(0, cell[a] - span);
      hi[a] = std::min(ncell_[a] - 1, cell[a] + span);
    }
    for (int cz = lo[2]; cz <= hi[2]; ++cz)
      for (int cy = lo[1]; cy <= hi[1]; ++cy) {
        const int row = ncell_[0] * (cy + ncell_[1] * cz);
        const int j0 = cell_start_[row + lo[0]], j1 = cell_start_[row + hi[0] + 1];
        for (int j = j0; j < j1; ++j) {
          double dx[D], r2 = 0;
          for (int a = 0; a < D; ++a) {
            dx[a] = xk[a] - fx_[a][j];
            r2 += dx[a] * dx[a];
          }
          if (r2 >= r2max) continue;
          Neighbour nb;
          nb.r = std::sqrt(r2);
          nb.m = fm_[j];
          for (int a = 0; a < D; ++a) nb.dx[a] = dx[a], nb.dv[a] = vk[a] - fv_[a][j];
          buffer_.push_back(nb);
        }
      }
  };
  gather(R);
  stats_.density_candidates += static_cast<long long>(buffer_.size());

  // Newton on G(H) = sum_j w(r_j/H) - target (monotone in H), bracketed, with bisection fallback.
  // Sums are accumulated at the current H; when the Newton step is below tolerance, the current
  // H and its sums are accepted together (METHODS §2.2).
  double lo = 0, hi = kInf;
  double S = 0, Sdn = 0, Srho = 0, Sdrho = 0, Sdiv = 0, Scurl[3] = {0, 0, 0}, count = 0;
  bool capped = false;
  for (int it = 0; it < 200; ++it) {
    S = Sdn = Srho = Sdrho = Sdiv = count = 0;
    Scurl[0] = Scurl[1] = Scurl[2] = 0;
    const double invH = 1.0 / H;
    double Sq = 0; // sum q w'(q)
    for (const Neighbour &nb : buffer_) {
      if (nb.r >= H) continue;
      const double q = nb.r * invH;
      const double w = K::w(q), dw = K::dw(q);
      S += w;
      Sq += q * dw;
      Srho += nb.m * w;
      Sdrho += nb.m * (D * w + q * dw);
      count += 1;
      if (nb.r > 0) {
        const double f = nb.m * dw / nb.r;
        double vdx = 0;
        for (int a = 0; a < D; ++a) vdx += nb.dv[a] * nb.dx[a];
        Sdiv += f * vdx;
        if constexpr (D == 2) Scurl[2] += f * (nb.dv[0] * nb.dx[1] - nb.dv[1] * nb.dx[0]);
        if constexpr (D == 3) {
          Scurl[0] += f * (nb.dv[1] * nb.dx[2] - nb.dv[2] * nb.dx[1]);
          Scurl[1] += f * (nb.dv[2] * nb.dx[0] - nb.dv[0] * nb.dx[2]);
          Scurl[2] += f * (nb.dv[0] * nb.dx[1] - nb.dv[1] * nb.dx[0]);
        }
      }
    }
    Sdn = D * S + Sq;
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
  if (capped && h_cap >= r_ext && !(cfg_.h_max > 0 && cfg_.h_max <= r_ext)) *need = std::max(*need, 1.3 * r_ext);

  const double CH = K::C / ipow<D>(H);
  const double rho = CH * Srho;
  fH_[k] = H;
  frho_[k] = rho;
  fngb_[k] = count;
  // Grad-h factor for h set by the number density (METHODS §2.3, SPHENIX form):
  // ftilde = (H/(d n)) drho/dH / (1 + (H/(d n)) dn/dH) = -Sdrho / (d S - Sdn); f_ij = 1 - ftilde / m_j.
  const double denom = D * S - Sdn;
  const double x_dn = -Sdn / (D * S);
  fgradh_[k] = (capped || x_dn < -0.9999 || denom <= 0) ? 0.0 : -Sdrho / denom;
  const double dWfac = CH / H; // C / H^(d+1)
  fdiv_[k] = -dWfac * Sdiv / rho;
  fcurl_[k] = dWfac * std::sqrt(Scurl[0] * Scurl[0] + Scurl[1] * Scurl[1] + Scurl[2] * Scurl[2]) / rho;
}

template <int D>
template <class K>
PetscErrorCode Hydro<D>::density_pass(double *need) {
  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(log_events().density, 0, 0, 0, 0));
  *need = 0;
  for (int cz = 0; cz < ncell_[2]; ++cz)
    for (int cy = 0; cy < ncell_[1]; ++cy)
      for (int cx = 0; cx < ncell_[0]; ++cx) {
        const int c = cx + ncell_[0] * (cy + ncell_[1] * cz);
        const int cell[3] = {cx, cy, cz};
        const int k0 = cell_start_[c], k1 = k0 + cell_owned_[c];
        for (int k = k0; k < k1; ++k) density_particle<K>(k, cell, need);
      }
  PetscCall(PetscLogFlops(60.0 * static_cast<double>(stats_.density_candidates)));
  PetscCall(PetscLogEventEnd(log_events().density, 0, 0, 0, 0));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D> PetscErrorCode Hydro<D>::exchange_derived() {
  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(log_events().halo, 0, 0, 0, 0));
  constexpr int stride = 6;
  PetscCall(halo_.exchange(
      stride,
      [&](int i, const double *, double *out) {
        const int k = frame_of_[i];
        out[0] = fH_[k], out[1] = frho_[k], out[2] = fP_[k], out[3] = fc_[k], out[4] = fgradh_[k];
        out[5] = fbalsara_[k];
      },
      recv_));
  const int ng = halo_.n_ghost();
  for (int g = 0; g < ng; ++g) {
    const double *rec = &recv_[static_cast<size_t>(stride) * g];
    const int k = frame_of_[n_own_ + g];
    fH_[k] = rec[0], frho_[k] = rec[1], fP_[k] = rec[2], fc_[k] = rec[3], fgradh_[k] = rec[4];
    fbalsara_[k] = rec[5];
  }
  const int n_src = n_own_ + ng;
  for (size_t q = 0; q < mirror_source_.size(); ++q) {
    const int k = frame_of_[n_src + static_cast<int>(q)], s = frame_of_[mirror_source_[q]];
    fH_[k] = fH_[s], frho_[k] = frho_[s], fP_[k] = fP_[s], fc_[k] = fc_[s], fgradh_[k] = fgradh_[s];
    fbalsara_[k] = fbalsara_[s];
  }
  PetscCall(PetscLogEventEnd(log_events().halo, 0, 0, 0, 0));
  PetscFunctionReturn(PETSC_SUCCESS);
}

template <int D>
template <class K>
void Hydro<D>::force_cell_pair(int a, int b) {
  const int ia0 = cell_start_[a], iown = ia0 + cell_owned_[a], ia1 = cell_start_[a + 1];
  const int jb0 = cell_start_[b], jown = jb0 + cell_owned_[b], jb1 = cell_start_[b + 1];
  const bool av = cfg_.av_type != AVType::None;
  const bool mg = cfg_.av_type == AVType::MonaghanGingold;
  const bool balsara = cfg_.av_switch == AVSwitch::Balsara;
  const double beta = cfg_.av_beta;
  long long pairs = 0;
  const double *x0 = fx_[0].data(), *x1 = fx_[D > 1 ? 1 : 0].data(), *x2 = fx_[D > 2 ? 2 : 0].data();
  const double *v0 = fv_[0].data(), *v1 = fv_[D > 1 ? 1 : 0].data(), *v2 = fv_[D > 2 ? 2 : 0].data();
  double *a0 = facc_[0].data(), *a1 = facc_[D > 1 ? 1 : 0].data(), *a2 = facc_[D > 2 ? 2 : 0].data();
  const double *H = fH_.data(), *m = fm_.data(), *rho = frho_.data(), *P = fP_.data(), *c = fc_.data();
  const double *g = fgradh_.data(), *B = fbalsara_.data(), *al = falpha_.data();
  double *du = fdudt_.data(), *vs = fvsig_.data();
  for (int i = ia0; i < ia1; ++i) {
    const bool i_owned = i < iown;
    if (a == b && !i_owned) break;
    const int j0 = a == b ? i + 1 : jb0;
    const int j1 = i_owned ? jb1 : jown;
    const double xi0 = x0[i], xi1 = x1[i], xi2 = x2[i];
    const double vi0 = v0[i], vi1 = v1[i], vi2 = v2[i];
    const double Hi = H[i], Hi2 = Hi * Hi, invHi = 1.0 / Hi, mi = m[i], invmi = 1.0 / mi;
    const double Ai = P[i] / (rho[i] * rho[i]), gi = g[i], ci = c[i], rhoi = rho[i];
    const double dWi = K::C / (ipow<D>(Hi) * Hi);
    const double ai_s = al[i], Bi = B[i];
    double acc0 = 0, acc1 = 0, acc2 = 0, dui = 0, vsi = vs[i];
    for (int j = j0; j < j1; ++j) {
      const double dx0 = xi0 - x0[j];
      const double dx1 = D > 1 ? xi1 - x1[j] : 0.0;
      const double dx2 = D > 2 ? xi2 - x2[j] : 0.0;
      const double r2 = dx0 * dx0 + dx1 * dx1 + dx2 * dx2;
      const double Hj = H[j], Hj2 = Hj * Hj;
      if (!(r2 < std::max(Hi2, Hj2)) || r2 == 0.0) continue;
      ++pairs;
      const double r = std::sqrt(r2), rinv = 1.0 / r;
      const double invHj = 1.0 / Hj;
      const double wi = r < Hi ? dWi * K::dw(r * invHi) : 0.0;
      const double wj = r < Hj ? K::C / (ipow<D>(Hj) * Hj) * K::dw(r * invHj) : 0.0;
      const double dv0 = vi0 - v0[j];
      const double dv1 = D > 1 ? vi1 - v1[j] : 0.0;
      const double dv2 = D > 2 ? vi2 - v2[j] : 0.0;
      const double vr = (dv0 * dx0 + dv1 * dx1 + dv2 * dx2) * rinv; // v_ij . xhat_ij
      const double mj = m[j];
      const double Aj = P[j] / (rho[j] * rho[j]);
      // Density-energy SPH with grad-h terms (METHODS §3a, f_ij = 1 - ftilde_i / m_j).
      const double ti = (mj - gi) * Ai * wi;
      const double tj = (mi - g[j]) * Aj * wj;
      double F = mi * ti + mj * tj; // pair force on i is -F xhat_ij
      double dui_p = ti * vr, duj_p = tj * vr;
      const double cj = c[j];
      const double vsig = ci + cj - 3.0 * std::min(0.0, vr);
      if (av && vr < 0.0) {
        const double fij = 1.0 - gi / mj, fji = 1.0 - g[j] / mi;
        const double gbar = 0.5 * (fij * wi + fji * wj);
        double alpha_ij = 0.5 * (ai_s + al[j]);
        if (balsara) alpha_ij *= 0.5 * (Bi + B[j]);
        const double rhobar = 0.5 * (rhoi + rho[j]);
        double Pi;
        if (!mg) { // Monaghan (1997) signal-velocity form (METHODS §4.2)
          Pi = -0.5 * alpha_ij * (ci + cj - beta * vr) * vr / rhobar;
        } else { // Monaghan-Gingold (METHODS §4.1), h in the Monaghan convention h = H/2
          const double hbar = 0.25 * (Hi + Hj);
          const double mu = hbar * vr * r / (r2 + 0.01 * hbar * hbar);
          const double sw = balsara ? 0.5 * (Bi + B[j]) : 1.0;
          Pi = (-alpha_ij * 0.5 * (ci + cj) * mu + beta * sw * mu * mu) / rhobar;
        }
        const double q = Pi * gbar;
        F += mi * mj * q;
        dui_p += 0.5 * mj * q * vr;
        duj_p += 0.5 * mi * q * vr;
      }
      const double Fr = F * rinv;
      acc0 -= Fr * dx0 * invmi;
      a0[j] += Fr * dx0 / mj;
      if constexpr (D > 1) {
        acc1 -= Fr * dx1 * invmi;
        a1[j] += Fr * dx1 / mj;
      }
      if constexpr (D > 2) {
        acc2 -= Fr * dx2 * invmi;
        a2[j] += Fr * dx2 / mj;
      }
      dui += dui_p;
      du[j] += duj_p;
      vsi = std::max(vsi, vsig);
      vs[j] = std::max(vs[j], vsig);
    }
    a0[i] += acc0;
    if constexpr (D > 1) a1[i] += acc1;
    if constexpr (D > 2) a2[i] += acc2;
    du[i] += dui;
    vs[i] = vsi;
  }
  stats_.pairs += pairs;
}

template <int D>
template <class K>
void Hydro<D>::force_pass() {
  PetscLogEventBegin(log_events().force, 0, 0, 0, 0);
  const int nc = static_cast<int>(cell_owned_.size());
  for (int a = 0; a < D; ++a) std::fill(facc_[a].begin(), facc_[a].end(), 0.0);
  fdudt_.assign(n_raw_, 0.0);
  fvsig_.resize(n_raw_);
  for (int k = 0; k < n_raw_; ++k) fvsig_[k] = 2.0 * fc_[k];
  cell_Hmax_.assign(nc, 0.0);
  for (int c = 0; c < nc; ++c)
    for (int k = cell_start_[c]; k < cell_start_[c + 1]; ++k) cell_Hmax_[c] = std::max(cell_Hmax_[c], fH_[k]);
  stats_.pairs = 0;
  for (int cz = 0; cz < ncell_[2]; ++cz)
    for (int cy = 0; cy < ncell_[1]; ++cy)
      for (int cx = 0; cx < ncell_[0]; ++cx) {
        const int ca = cx + ncell_[0] * (cy + ncell_[1] * cz);
        if (cell_start_[ca] == cell_start_[ca + 1]) continue;
        const double Ha = cell_Hmax_[ca];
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
            for (int ox = -span[0]; ox <= span[0]; ++ox) {
              const int bx = cx + ox;
              if (bx < 0 || bx >= ncell_[0]) continue;
              const int cb = bx + ncell_[0] * (by + ncell_[1] * bz);
              if (cell_start_[cb] == cell_start_[cb + 1]) continue;
              const double Hb = cell_Hmax_[cb];
              // Each cell pair once, from the cell with the larger maximum support (ties: lower index).
              if (Hb > Ha || (Hb == Ha && cb < ca)) continue;
              if (cell_owned_[ca] == 0 && cell_owned_[cb] == 0) continue;
              const double dxm = std::max(0, std::abs(ox) - 1) * cell_edge_[0];
              if (dxm * dxm + dy * dy + dz * dz >= Ha * Ha) continue;
              force_cell_pair<K>(ca, cb);
            }
          }
        }
      }
  PetscLogFlops(115.0 * static_cast<double>(stats_.pairs));
  PetscLogEventEnd(log_events().force, 0, 0, 0, 0);
}

template <int D> PetscErrorCode Hydro<D>::evaluate(const HydroState &in, HydroOutput &out) {
  PetscFunctionBeginUser;
  n_own_ = in.n;
  raw_x_.assign(in.x, in.x + static_cast<size_t>(D) * n_own_);
  raw_v_.assign(in.v, in.v + static_cast<size_t>(D) * n_own_);
  raw_m_.assign(in.m, in.m + n_own_);
  raw_u_.assign(in.u, in.u + n_own_);
  raw_H_.assign(in.H, in.H + n_own_);
  if (in.alpha) raw_alpha_.assign(in.alpha, in.alpha + n_own_);
  else raw_alpha_.assign(n_own_, cfg_.av_alpha);
  for (int i = 0; i < n_own_; ++i) wrap(&raw_x_[static_cast<size_t>(D) * i]);

  double local_hmax = 0;
  for (int i = 0; i < n_own_; ++i) local_hmax = std::max(local_hmax, raw_H_[i]);
  if (r_cut_ <= 0) {
    PetscCallMPI(MPI_Allreduce(&local_hmax, &r_cut_, 1, MPI_DOUBLE, MPI_MAX, dom_.comm));
    r_cut_ *= 1.1;
  }
  stats_.halo_retries = 0;
  stats_.density_candidates = 0;
  const double width = dom_.min_width();
  for (;;) {
    // Ghost depth must fit the narrowest decomposed subdomain (or the box, for a single periodic rank).
    double limit = width;
    for (int a = 0; a < D; ++a)
      if (dom_.procs[a] == 1 && !box_.periodic(a)) limit = std::max(limit, 0.0);
    PetscCheck(r_cut_ <= limit * (1 + 1e-12), dom_.comm, PETSC_ERR_USER,
               "the kernel support grew to %.4g, more than the narrowest subdomain (%.4g) can hold: use fewer "
               "ranks or bound it with -sph_h_max",
               r_cut_ / 1.1, limit);
    n_raw_ = n_own_;
    raw_x_.resize(static_cast<size_t>(D) * n_own_), raw_v_.resize(static_cast<size_t>(D) * n_own_);
    raw_m_.resize(n_own_), raw_u_.resize(n_own_), raw_H_.resize(n_own_), raw_alpha_.resize(n_own_);
    PetscCall(build_frame(in));
    double need = 0, gneed;
    PetscCall(dispatch_kernel<D>(cfg_.kernel, [&](auto tag) {
      using K = typename decltype(tag)::type;
      return this->template density_pass<K>(&need);
    }));
    PetscCallMPI(MPI_Allreduce(&need, &gneed, 1, MPI_DOUBLE, MPI_MAX, dom_.comm));
    if (gneed <= 0) break;
    r_cut_ = std::min(std::max(gneed, 1.3 * r_cut_), limit);
    ++stats_.halo_retries;
    PetscCheck(stats_.halo_retries < 20, dom_.comm, PETSC_ERR_CONV_FAILED,
               "smoothing lengths did not converge within the halo after 20 enlargements");
  }

  // Equation of state and switch factors of owned particles.
  const double g = cfg_.gamma;
  const bool balsara = cfg_.av_switch == AVSwitch::Balsara;
  for (int c = 0; c < static_cast<int>(cell_owned_.size()); ++c)
    for (int k = cell_start_[c]; k < cell_start_[c] + cell_owned_[c]; ++k) {
      fP_[k] = (g - 1.0) * frho_[k] * fu_[k];
      fc_[k] = std::sqrt(g * (g - 1.0) * std::max(fu_[k], 0.0));
      if (balsara) { // Balsara (1995), METHODS §4.3, h = H / gamma_K (Dehnen-Aly)
        const double h = fH_[k] / kernel_info(cfg_.kernel).gamma_K[D - 1];
        const double ad = std::fabs(fdiv_[k]);
        const double den = ad + fcurl_[k] + cfg_.balsara_epsilon * fc_[k] / h;
        fbalsara_[k] = den > 0 ? ad / den : 0.0;
      }
    }
  PetscCall(exchange_derived());
  dispatch_kernel<D>(cfg_.kernel, [&](auto tag) {
    using K = typename decltype(tag)::type;
    this->template force_pass<K>();
  });

  // Results in owned order; time step and statistics.
  double dt_local = kInf, ngb[3] = {0, kInf, 0}, hmax = 0;
  for (int i = 0; i < n_own_; ++i) {
    const int k = frame_of_[i];
    for (int a = 0; a < D; ++a) out.accel[D * i + a] = facc_[a][k];
    out.dudt[i] = fdudt_[k];
    in.H[i] = fH_[k];
    if (out.rho) out.rho[i] = frho_[k];
    if (out.P) out.P[i] = fP_[k];
    if (out.c) out.c[i] = fc_[k];
    if (out.gradh) out.gradh[i] = fgradh_[k];
    if (out.div_v) out.div_v[i] = fdiv_[k];
    if (out.curl_v) out.curl_v[i] = fcurl_[k];
    if (out.v_signal) out.v_signal[i] = fvsig_[k];
    if (out.balsara) out.balsara[i] = fbalsara_[k];
    if (out.neighbours) out.neighbours[i] = fngb_[k];
    if (fvsig_[k] > 0) dt_local = std::min(dt_local, 2.0 * cfg_.cfl * fH_[k] / fvsig_[k]);
    ngb[0] += fngb_[k];
    ngb[1] = std::min(ngb[1], fngb_[k]);
    ngb[2] = std::max(ngb[2], fngb_[k]);
    hmax = std::max(hmax, fH_[k]);
  }
  double red_min[3] = {dt_local, ngb[1], -ngb[2]}, gmin[3];
  double red_sum[2] = {ngb[0], static_cast<double>(n_own_)}, gsum[2];
  PetscCallMPI(MPI_Allreduce(red_min, gmin, 3, MPI_DOUBLE, MPI_MIN, dom_.comm));
  PetscCallMPI(MPI_Allreduce(red_sum, gsum, 2, MPI_DOUBLE, MPI_SUM, dom_.comm));
  PetscCallMPI(MPI_Allreduce(&hmax, &stats_.H_max, 1, MPI_DOUBLE, MPI_MAX, dom_.comm));
  stats_.dt_cfl = gmin[0];
  stats_.neighbours_min = gmin[1];
  stats_.neighbours_max = -gmin[2];
  stats_.neighbours_mean = gsum[1] > 0 ? gsum[0] / gsum[1] : 0;
  stats_.r_cut = r_cut_;
  stats_.bytes_halo = halo_.bytes_sent();
  // Next evaluation's halo: 10% above the largest support radius (it is enlarged on demand).
  r_cut_ = 1.1 * stats_.H_max;
  PetscFunctionReturn(PETSC_SUCCESS);
}

template class Hydro<1>;
template class Hydro<2>;
template class Hydro<3>;

} // namespace sph
