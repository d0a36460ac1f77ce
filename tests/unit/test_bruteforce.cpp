// The production cell/list loops against an O(N^2) sum over explicit periodic or mirror images
// (STYLE §5): density, grad-h factor, div/curl v, accelerations and du/dt to 1e-12 relative (and the
// gradient pass: grad v, the Cullen-Dehnen signal velocity and local alpha, the Laplacian of u and the
// largest neighbour alpha of SPHENIX conduction; the viscosity on reconstructed velocities), for
// randomly perturbed particles with varying masses and smoothing lengths, in 1-D, 2-D and 3-D,
// periodic and between reflecting walls. Runs on any number of ranks (results are gathered; the
// reference sums are shared out over the ranks).
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <ostream>
#include <vector>

#include "sph/domain.hpp"
#include "sph/hydro.hpp"
#include "sph/scene.hpp"
#include "sph/viscosity.hpp"

using namespace sph;

namespace {

struct CaseSetup {
  KernelType kernel;
  bool periodic;
  AVType av;
  Formulation form = Formulation::SSPH;
  ACType ac = ACType::None;
  bool per_particle_alpha = false; // alpha from the state (time-dependent switches)
  double ambient = 0.0;            // -eos_ambient_pressure P_b
  GradientType gradient = GradientType::Kernel;
  bool reconstruct = false; // -av_reconstruct linear_approaching (receding: linear)
  bool receding = false;
};

struct Image {
  double x[3], v[3];
  int src;
  int refl; // axes reflected (mirror images)
};

template <int D> int lattice_n() { return D == 1 ? 320 : D == 2 ? 18 : 14; }

template <int D, class K> void run_case(const CaseSetup &s) {
  MPI_Comm comm = PETSC_COMM_WORLD;
  int rank, nranks;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &nranks);
  Config cfg;
  cfg.dim = D;
  cfg.kernel = s.kernel;
  cfg.eta = 1.2;
  cfg.h_tolerance = 1e-11;
  cfg.av_type = s.av;
  cfg.av_alpha = 0.8;
  cfg.av_beta = s.av == AVType::MonaghanGingold ? 1.6 : 3.0;
  cfg.av_switch = AVSwitch::Balsara;
  cfg.gamma = 5.0 / 3.0;
  cfg.formulation = s.form;
  cfg.ac_type = s.ac;
  cfg.ac_alpha = 0.7;
  cfg.ambient_pressure = s.ambient;
  cfg.gradient = s.gradient;
  cfg.av_reconstruct = s.reconstruct;
  cfg.av_reconstruct_cap = 2.5; // exercised: the cap binds in some pairs, not in others
  cfg.av_reconstruct_receding = s.receding;
  // vnr: a high isotropy threshold so that the blend of corrected and kernel div v is exercised
  if (s.av == AVType::VNR) cfg.gradient_isotropy = D == 3 ? 0.99 : 0.95;
  // With per-particle alpha the Cullen-Dehnen switch is on: its gradient pass is checked too
  // (the Balsara factor is then off, as for that switch).
  if (s.per_particle_alpha) cfg.av_switch = AVSwitch::CullenDehnen;
  Box box;
  for (int a = 0; a < 3; ++a) box.boundary[a] = s.periodic ? Box::Boundary::Periodic : Box::Boundary::Mirror;

  // Global particle set (identical on every rank): perturbed lattice, varying m, u, v, H guess.
  const int n1 = lattice_n<D>();
  int N = 1;
  for (int a = 0; a < D; ++a) N *= n1;
  const double dx = 1.0 / n1;
  std::vector<double> X(3 * N, 0.0), V(3 * N, 0.0), M(N), U(N), Hg(N), AL(N), AD(N), AP(3 * N, 0.0);
  for (int p = 0; p < N; ++p) {
    int c[3] = {p % n1, (p / n1) % n1, p / (n1 * n1)};
    for (int a = 0; a < D; ++a) {
      X[3 * p + a] = (c[a] + 0.5 + 0.5 * (hash_uniform(p, 1 + a) - 0.5)) * dx;
      V[3 * p + a] = 0.6 * (hash_uniform(p, 5 + a) - 0.5);
    }
    M[p] = std::pow(dx, D) * (1.0 + 0.4 * (hash_uniform(p, 9) - 0.5));
    U[p] = 1.0 + 0.8 * hash_uniform(p, 10);
    Hg[p] = K::gamma_K * cfg.eta * dx * (1.0 + 0.3 * (hash_uniform(p, 11) - 0.5));
    AL[p] = s.per_particle_alpha ? 0.2 + 1.5 * hash_uniform(p, 12) : cfg.av_alpha;
    AD[p] = 0.1 + 0.8 * hash_uniform(p, 13);
    for (int a = 0; a < D; ++a) AP[3 * p + a] = hash_uniform(p, 14 + a) - 0.5;
  }
  double hmax = *std::max_element(Hg.begin(), Hg.end());
  Domain dom;
  ASSERT_EQ(dom.create(comm, box, D, hmax, 1.1 * hmax), 0);
  std::vector<int> mine;
  for (int p = 0; p < N; ++p)
    if (dom.owner(&X[3 * p]) == rank) mine.push_back(p);
  const int n = static_cast<int>(mine.size());
  std::vector<double> x(D * n), v(D * n), m(n), u(n), H(n), al(n), ad(n), ap(D * n);
  for (int k = 0; k < n; ++k) {
    const int p = mine[k];
    for (int a = 0; a < D; ++a) x[D * k + a] = X[3 * p + a], v[D * k + a] = V[3 * p + a], ap[D * k + a] = AP[3 * p + a];
    m[k] = M[p], u[k] = U[p], H[k] = Hg[p], al[k] = AL[p], ad[k] = AD[p];
  }
  std::vector<double> acc(D * n), du(n), rho(n), P(n), c(n), gradh(n), div(n), curl(n), vsig(n), bal(n);
  std::vector<double> gv(D * D * n), lap(n), aloc(n), vcd(n), amax(n), q(n);
  Hydro<D> hydro(cfg, box, dom);
  hydro.set_r_cut(1.1 * hmax);
  HydroState in;
  in.n = n, in.x = x.data(), in.v = v.data(), in.u = u.data(), in.m = m.data(), in.H = H.data();
  if (s.per_particle_alpha) in.alpha = al.data(), in.accel_prev = ap.data();
  if (s.ac == ACType::Sphenix) in.alpha_diff = ad.data();
  HydroOutput out;
  out.accel = acc.data(), out.dudt = du.data(), out.rho = rho.data(), out.P = P.data(), out.c = c.data();
  out.gradh = gradh.data(), out.div_v = div.data(), out.curl_v = curl.data(), out.v_signal = vsig.data();
  out.balsara = bal.data();
  out.grad_v = gv.data(), out.laplace_u = lap.data(), out.alpha_loc = aloc.data(), out.vsig_cd = vcd.data();
  out.alpha_max_ngb = amax.data(), out.energy_density = q.data();
  ASSERT_EQ(hydro.evaluate(in, out), 0);

  // Gather the production results by particle index.
  auto gather = [&](const std::vector<double> &loc, int nc) {
    std::vector<double> g(static_cast<size_t>(nc) * N, 0.0), r(g.size());
    for (int k = 0; k < n; ++k)
      for (int q = 0; q < nc; ++q) g[static_cast<size_t>(nc) * mine[k] + q] = loc[static_cast<size_t>(nc) * k + q];
    MPI_Allreduce(g.data(), r.data(), static_cast<int>(g.size()), MPI_DOUBLE, MPI_SUM, comm);
    return r;
  };
  const std::vector<double> gH = gather(H, 1), grho = gather(rho, 1), ggh = gather(gradh, 1), gdiv = gather(div, 1),
                            gcurl = gather(curl, 1), gacc = gather(acc, D), gdu = gather(du, 1);
  const std::vector<double> ggv = gather(gv, D * D), glap = gather(lap, 1), gq = gather(q, 1);
  const bool disph = s.form == Formulation::DISPH;

  // Images: periodic shifts or mirror reflections in every combination of axes.
  std::vector<Image> img;
  int combos = 1;
  for (int a = 0; a < D; ++a) combos *= 3;
  for (int p = 0; p < N; ++p)
    for (int cmb = 0; cmb < combos; ++cmb) {
      Image im;
      im.src = p;
      im.refl = 0;
      int t = cmb;
      for (int a = 0; a < 3; ++a) im.x[a] = X[3 * p + a], im.v[a] = V[3 * p + a];
      for (int a = 0; a < D; ++a, t /= 3) {
        const int o = t % 3 - 1;
        if (!o) continue;
        if (s.periodic) im.x[a] += o;
        else {
          im.x[a] = o < 0 ? -im.x[a] : 2.0 - im.x[a];
          im.v[a] = -im.v[a];
          im.refl |= 1 << a;
        }
      }
      img.push_back(im);
    }

  // The reference's particles are shared out over the ranks (particle i on rank i mod P); after each pass
  // the ranks' parts are summed (an entry is written by one rank only, zero elsewhere).
  auto ref_mine = [&](int i) { return i % nranks == rank; };
  auto sum_up = [&](std::vector<double> &a) {
    MPI_Allreduce(MPI_IN_PLACE, a.data(), static_cast<int>(a.size()), MPI_DOUBLE, MPI_SUM, comm);
  };
  auto sum_count = [&](long &c) { MPI_Allreduce(MPI_IN_PLACE, &c, 1, MPI_LONG, MPI_SUM, comm); };

  // Reference density pass at the production H.
  const double g = cfg.gamma;
  std::vector<double> Rrho(N), Rgh(N), Rdiv(N), Rcurl(N), RP(N), Rc(N), RB(N), RQ(N);
  double worst_constraint = 0;
  const double target = std::pow(K::gamma_K * cfg.eta, D) / K::C;
  for (int i = 0; i < N; ++i) {
    if (!ref_mine(i)) continue;
    const double Hi = gH[i];
    double S = 0, Sq = 0, Sr = 0, Sdr = 0, Sd = 0, C3[3] = {0, 0, 0}, SU = 0, SdU = 0;
    for (const Image &im : img) {
      double d[3] = {0, 0, 0}, dv[3] = {0, 0, 0}, r2 = 0;
      for (int a = 0; a < D; ++a) {
        d[a] = X[3 * i + a] - im.x[a];
        dv[a] = V[3 * i + a] - im.v[a];
        r2 += d[a] * d[a];
      }
      const double r = std::sqrt(r2);
      if (r >= Hi) continue;
      const double q = r / Hi, w = K::w(q), dw = K::dw(q), mj = M[im.src];
      S += w, Sq += q * dw, Sr += mj * w, Sdr += mj * (D * w + q * dw);
      SU += mj * U[im.src] * w, SdU += mj * U[im.src] * (D * w + q * dw);
      if (r > 0) {
        const double f = mj * dw / r;
        Sd += f * (dv[0] * d[0] + dv[1] * d[1] + dv[2] * d[2]);
        C3[0] += f * (dv[1] * d[2] - dv[2] * d[1]);
        C3[1] += f * (dv[2] * d[0] - dv[0] * d[2]);
        C3[2] += f * (dv[0] * d[1] - dv[1] * d[0]);
      }
    }
    worst_constraint = std::max(worst_constraint, std::fabs(S - target) / target);
    const double CH = K::C / std::pow(Hi, D);
    Rrho[i] = CH * Sr;
    Rgh[i] = (disph ? -SdU : -Sdr) / (D * S - (D * S + Sq));
    RQ[i] = CH * SU;
    Rdiv[i] = -(CH / Hi) * Sd / Rrho[i];
    Rcurl[i] = D == 1 ? 0.0 : (CH / Hi) * std::sqrt(C3[0] * C3[0] + C3[1] * C3[1] + C3[2] * C3[2]) / Rrho[i];
    RP[i] = disph ? (g - 1) * RQ[i] : (g - 1) * Rrho[i] * U[i];
    Rc[i] = std::sqrt(g * RP[i] / Rrho[i]);
    const double h = Hi / K::gamma_K;
    RB[i] = s.per_particle_alpha ? 1.0
                                 : std::fabs(Rdiv[i]) / (std::fabs(Rdiv[i]) + Rcurl[i] + cfg.balsara_epsilon * Rc[i] / h);
  }
  for (std::vector<double> *a : {&Rrho, &Rgh, &Rdiv, &Rcurl, &RP, &Rc, &RB, &RQ}) sum_up(*a);
  MPI_Allreduce(MPI_IN_PLACE, &worst_constraint, 1, MPI_DOUBLE, MPI_MAX, comm);
  EXPECT_LT(worst_constraint, 1e-8) << "smoothing lengths do not satisfy the number-density constraint";

  // Corrected gradient: L_i = I + w (M_i^-1 - I), M_i = -sum_j V_j x_ij x_ij^T W'(H_i) / r, V = m / rho
  // (DISPH: U / q).
  const bool corr = s.gradient != GradientType::Kernel, central = s.gradient == GradientType::CorrectedCentral;
  std::vector<double> RL(static_cast<size_t>(D) * D * N, 0.0);
  for (int i = 0; i < N; ++i) {
    if (!ref_mine(i)) continue;
    for (int a = 0; a < D; ++a) RL[D * D * i + D * a + a] = 1.0;
    if (!corr) continue;
    const double Hi = gH[i];
    double Mi[9] = {}, Li[9];
    for (const Image &im : img) {
      double d[3] = {0, 0, 0}, r2 = 0;
      for (int a = 0; a < D; ++a) d[a] = X[3 * i + a] - im.x[a], r2 += d[a] * d[a];
      const double r = std::sqrt(r2);
      if (r == 0 || r >= Hi) continue;
      const double wt = K::C / std::pow(Hi, D + 1) * K::dw(r / Hi) / r, Vj = disph ? (g - 1) * M[im.src] * U[im.src] / RP[im.src] : M[im.src] / Rrho[im.src];
      for (int a = 0; a < D; ++a)
        for (int b = 0; b < D; ++b) Mi[D * a + b] -= Vj * d[a] * d[b] * wt;
    }
    // smallest eigenvalue by Jacobi rotations (independent of the production closed forms)
    if (!invert_matrix(D, Mi, Li)) {
      ADD_FAILURE() << "singular moment matrix of particle " << i;
      continue;
    }
    double lam[3], nv[3], tr = 0;
    symmetric_eigen(D, Mi, lam, nv);
    const double lmax_inv = 1.0 / lam[0];
    for (int a = 0; a < D; ++a) tr += Mi[D * a + a] / D;
    const double iso = (1.0 / lmax_inv) / tr, w = std::clamp(2.0 * iso / cfg.gradient_isotropy - 1.0, 0.0, 1.0);
    for (int e = 0; e < D * D; ++e) RL[D * D * i + e] = (e % (D + 1) == 0 ? 1.0 : 0.0) * (1 - w) + w * Li[e];
    // what the correction is for: with L = M^-1 the gradient estimate sum_j V_j (f_j - f_i) L grad W
    // of a linear field f = g.x is exact
    const double gl[3] = {0.3, -0.7, 0.2};
    double est[3] = {0, 0, 0};
    for (const Image &im : img) {
      double d[3] = {0, 0, 0}, r2 = 0, df = 0;
      for (int a = 0; a < D; ++a) d[a] = X[3 * i + a] - im.x[a], r2 += d[a] * d[a], df -= gl[a] * d[a];
      const double r = std::sqrt(r2);
      if (r == 0 || r >= Hi) continue;
      const double wt = K::C / std::pow(Hi, D + 1) * K::dw(r / Hi) / r;
      const double Vj = disph ? (g - 1) * M[im.src] * U[im.src] / RP[im.src] : M[im.src] / Rrho[im.src];
      for (int a = 0; a < D; ++a)
        for (int b = 0; b < D; ++b) est[a] += Vj * df * Li[D * a + b] * wt * d[b];
    }
    for (int a = 0; a < D; ++a) EXPECT_NEAR(est[a], gl[a], 1e-12) << "corrected gradient of a linear field";
  }
  sum_up(RL);

  // The gradient pass's sums of particle i at its own H: D = -sum_j m_j v_ij x_ij^T W'/r and
  // T = -sum_j m_j x_ij x_ij^T W'/r (grad v = D T^-1), for vnr and the reconstruction.
  auto gradient_sums = [&](int i, double *Gd, double *Tm) {
    const double Hi = gH[i];
    for (const Image &im : img) {
      double d[3] = {0, 0, 0}, dv[3] = {0, 0, 0}, r2 = 0;
      for (int a = 0; a < D; ++a) d[a] = X[3 * i + a] - im.x[a], dv[a] = V[3 * i + a] - im.v[a], r2 += d[a] * d[a];
      const double r = std::sqrt(r2);
      if (r == 0 || r >= Hi) continue;
      const double wt = M[im.src] * K::C / std::pow(Hi, D + 1) * K::dw(r / Hi) / r;
      for (int a = 0; a < D; ++a)
        for (int b = 0; b < D; ++b) Gd[D * a + b] -= dv[a] * d[b] * wt, Tm[D * a + b] -= d[a] * d[b] * wt;
    }
  };

  // -av_type vnr: the viscous pressure over rho^2 of each particle, Q = alpha B s (c + beta s) / rho with
  // s = max(0, -div v) H / 2 and div v the trace of the matrix-corrected gradient D T^-1.
  const bool vnr = s.av == AVType::VNR;
  std::vector<double> RQv(N, 0.0);
  long nblend = 0;
  for (int i = 0; vnr && i < N; ++i) {
    if (!ref_mine(i)) continue;
    const double Hi = gH[i];
    double Gd[9] = {}, Tm[9] = {}, Ti[9];
    gradient_sums(i, Gd, Tm);
    if (!invert_matrix(D, Tm, Ti)) {
      ADD_FAILURE() << "singular T of particle " << i;
      continue;
    }
    double dvg = 0;
    for (int a = 0; a < D; ++a)
      for (int c2 = 0; c2 < D; ++c2) dvg += Gd[D * a + c2] * Ti[D * c2 + a];
    // blended into the kernel div v by the isotropy weight of T (eigenvalues by Jacobi rotations,
    // independent of the production closed forms)
    double lam[3], nv[3], tr = 0;
    symmetric_eigen(D, Tm, lam, nv);
    for (int a = 0; a < D; ++a) tr += Tm[D * a + a] / D;
    const double lmax_inv = 1.0 / lam[0];
    const double wv = std::clamp(2.0 * (1.0 / lmax_inv) / tr / cfg.gradient_isotropy - 1.0, 0.0, 1.0);
    dvg = wv * dvg + (1 - wv) * Rdiv[i];
    if (Rdiv[i] >= 0) dvg = 0; // only where the kernel estimate is compressive too (heating >= 0)
    nblend += wv > 0 && wv < 1;
    const double sc = dvg < 0 ? -dvg * 0.5 * Hi : 0.0;
    RQv[i] = AL[i] * RB[i] * sc * (Rc[i] + cfg.av_beta * sc) / Rrho[i];
  }
  sum_up(RQv);
  sum_count(nblend);
  if (vnr) { // the test must exercise both compressed and expanding particles
    const long nq = std::count_if(RQv.begin(), RQv.end(), [](double q) { return q > 0; });
    EXPECT_GT(nq, N / 5);
    EXPECT_LT(nq, N - N / 5);
    if (D > 1) {
      EXPECT_GT(nblend, N / 10) << "the corrected/kernel div v blend is not exercised";
    }
  }

  // -av_reconstruct linear: each particle's matrix-corrected grad v = D T^-1 (zero where T is singular)
  // and mean spacing (m / rho)^(1/D).
  std::vector<double> RGr(static_cast<size_t>(D) * D * N, 0.0), Rspc(N);
  for (int i = 0; s.reconstruct && i < N; ++i) {
    if (!ref_mine(i)) continue;
    double Gd[9] = {}, Tm[9] = {}, Ti[9];
    gradient_sums(i, Gd, Tm);
    if (!invert_matrix(D, Tm, Ti)) {
      ADD_FAILURE() << "singular T of particle " << i;
      continue;
    }
    for (int a = 0; a < D; ++a)
      for (int b = 0; b < D; ++b)
        for (int c2 = 0; c2 < D; ++c2) RGr[D * D * i + D * a + b] += Gd[D * a + c2] * Ti[D * c2 + b];
    Rspc[i] = std::pow(M[i] / Rrho[i], 1.0 / D);
  }
  sum_up(RGr);
  sum_up(Rspc);
  long n_limited = 0, n_faded = 0; // pairs with 0 < phi < 1, and pairs closer than the spacing

  // Reference force pass.
  std::vector<double> Racc(D * N, 0.0), Rdu(N, 0.0);
  // Formulation weights: X = m (SSPH) or U = m u (DISPH); A = P/rho^2 or (gamma-1) u / q.
  std::vector<double> XW(N), AW(N);
  for (int i = 0; i < N; ++i) {
    XW[i] = disph ? M[i] * U[i] : M[i];
    AW[i] = disph ? (g - 1) * U[i] / RQ[i] : RP[i] / (Rrho[i] * Rrho[i]);
  }
  double RdV = 0; // rate of the total volume sum m/rho (SSPH) or U/q (DISPH): m du/dt = -P dV/dt
  const double Pb = s.ambient;
  std::vector<double> RG(static_cast<size_t>(D) * D * N, 0.0), RT(static_cast<size_t>(D) * D * N, 0.0), Rlap(N, 0.0);
  // Cullen-Dehnen sums: the previous accelerations' D (as for v), the limiter sum
  // R_i = sum_j sign(div_j) m_j W(H_i) (self included), the CD signal velocity (>= c_i); SPHENIX
  // conduction: the largest neighbour alpha.
  std::vector<double> RDa(static_cast<size_t>(D) * D * N, 0.0), RR(N, 0.0), Rvcd(N, 0.0), Ramax(N, 0.0);
  for (int i = 0; i < N; ++i) {
    if (!ref_mine(i)) continue;
    RR[i] = (Rdiv[i] > 0 ? 1.0 : -1.0) * M[i] * K::C / std::pow(gH[i], D) * K::w(0.0);
    Rvcd[i] = Rc[i];
  }
  for (int i = 0; i < N; ++i) {
    if (!ref_mine(i)) continue;
    const double Hi = gH[i], Ai = AW[i];
    for (const Image &im : img) {
      const int j = im.src;
      double d[3] = {0, 0, 0}, dv[3] = {0, 0, 0}, r2 = 0;
      for (int a = 0; a < D; ++a) {
        d[a] = X[3 * i + a] - im.x[a];
        dv[a] = V[3 * i + a] - im.v[a];
        r2 += d[a] * d[a];
      }
      const double r = std::sqrt(r2), Hj = gH[j];
      if (r == 0 || r >= std::max(Hi, Hj)) continue;
      const double wi = r < Hi ? K::C / std::pow(Hi, D + 1) * K::dw(r / Hi) : 0.0;
      const double wj = r < Hj ? K::C / std::pow(Hj, D + 1) * K::dw(r / Hj) : 0.0;
      const double vr = (dv[0] * d[0] + dv[1] * d[1] + dv[2] * d[2]) / r;
      const double mi = M[i], mj = M[j], Aj = AW[j];
      const double ti = (XW[j] - Rgh[i]) * Ai * wi, tj = (XW[i] - Rgh[j]) * Aj * wj;
      double F = corr ? 0.0 : mi * ti + mj * tj, dui = corr ? 0.0 : ti * vr;
      if (corr) { // pressure force on i: -(m_i t_i L_i + m_j t_j L_j) xhat; work t_i v_ij . L_i xhat
        double ei[3] = {0, 0, 0}, ej[3] = {0, 0, 0};
        for (int a = 0; a < D; ++a)
          for (int b = 0; b < D; ++b) {
            const double sab = ((im.refl >> a & 1) ? -1.0 : 1.0) * ((im.refl >> b & 1) ? -1.0 : 1.0);
            ei[a] += RL[D * D * i + D * a + b] * d[b] / r;
            ej[a] += sab * RL[D * D * j + D * a + b] * d[b] / r;
          }
        if (central) {
          double si = 0, sj = 0;
          for (int a = 0; a < D; ++a) si += ei[a] * d[a] / r, sj += ej[a] * d[a] / r;
          for (int a = 0; a < D; ++a) ei[a] = si * d[a] / r, ej[a] = sj * d[a] / r;
        }
        for (int a = 0; a < D; ++a) {
          Racc[D * i + a] -= (mi * ti * ei[a] + mj * tj * ej[a]) / mi;
          dui += ti * dv[a] * ei[a];
        }
      }
      RdV -= mi * ti * vr / RP[i];
      // ambient pressure: the same pair force with P_k replaced by -P_b (A_k -> -A_k P_b / P_k)
      F -= mi * (XW[j] - Rgh[i]) * Ai * Pb / RP[i] * wi + mj * (XW[i] - Rgh[j]) * Aj * Pb / RP[j] * wj;
      const double fij = 1 - Rgh[i] / XW[j], fji = 1 - Rgh[j] / XW[i];
      // Gradient-pass sums of particle i (matrix-corrected grad v, Laplacian of u).
      if (r < Hi)
        for (int a = 0; a < D; ++a)
          for (int b = 0; b < D; ++b) {
            RG[D * D * i + D * a + b] -= mj * dv[a] * d[b] * wi / r;
            RT[D * D * i + D * a + b] -= mj * d[a] * d[b] * wi / r;
          }
      if (r < Hi) Rlap[i] += 2.0 * mj / Rrho[j] * (U[i] - U[j]) * wi / r;
      if (s.per_particle_alpha && r < Hi) {
        for (int a = 0; a < D; ++a) { // mirror images carry reflected accelerations
          const double da = AP[3 * i + a] - ((im.refl >> a & 1) ? -1.0 : 1.0) * AP[3 * j + a];
          for (int b = 0; b < D; ++b) RDa[D * D * i + D * a + b] -= mj * da * d[b] * wi / r;
        }
        RR[i] += (Rdiv[j] > 0 ? 1.0 : -1.0) * mj * K::C / std::pow(Hi, D) * K::w(r / Hi);
        Rvcd[i] = std::max(Rvcd[i], 0.5 * (Rc[i] + Rc[j]) - std::min(0.0, vr));
      }
      if (s.ac == ACType::Sphenix && r < Hi) Ramax[i] = std::max(Ramax[i], AL[j]);
      if (s.ac == ACType::Price08) {
        const double rb = 0.5 * (Rrho[i] + Rrho[j]);
        dui += mj * cfg.ac_alpha * std::sqrt(std::fabs(RP[i] - RP[j]) / rb) * (U[i] - U[j]) * 0.5 * (wi + wj) / rb;
      }
      if (s.ac == ACType::Sphenix) {
        const double ab = (RP[i] * AD[i] + RP[j] * AD[j]) / (RP[i] + RP[j]);
        const double vD = ab * 0.5 * (std::sqrt(2 * std::fabs(RP[i] - RP[j]) / (Rrho[i] + Rrho[j])) + std::fabs(vr));
        dui += mj * vD * (U[i] - U[j]) * (fij * wi / Rrho[i] + fji * wj / Rrho[j]);
      }
      if (vnr) { // bulk viscous pressure: the pressure force with Q for A (no grad-h factors)
        F += mi * mj * (RQv[i] * wi + RQv[j] * wj);
        dui += mj * RQv[i] * wi * vr;
      }
      // the approach speed the viscosity sees: with -av_reconstruct, that of v_i - G_i x_ij / 2 and
      // v_j + G_j x_ij / 2 (a mirror image's gradient is S G S), limited (van Leer) and faded for pairs
      // closer than the larger mean spacing s: phi / (1 + z + z^2 / 2 + z^3 / 6), z = ((s - r) / (0.1 H))^2
      // (linear_approaching: only approaching pairs, vr < 0, are damped, at most at k = -av_reconstruct_cap
      // times their approach speed; linear: every pair with vw < 0)
      double vw = vr;
      if (s.reconstruct) {
        double qi = 0, qj = 0;
        for (int a = 0; a < D; ++a)
          for (int b = 0; b < D; ++b) {
            const double sab = ((im.refl >> a & 1) ? -1.0 : 1.0) * ((im.refl >> b & 1) ? -1.0 : 1.0);
            qi += d[a] * RGr[D * D * i + D * a + b] * d[b];
            qj += d[a] * sab * RGr[D * D * j + D * a + b] * d[b];
          }
        const double phi = qi * qj > 0 ? 4 * qi * qj / ((qi + qj) * (qi + qj)) : 0.0;
        const double sp = std::max(Rspc[i], Rspc[j]), z = std::pow(std::max(0.0, (sp - r) / (0.1 * std::max(Hi, Hj))), 2);
        vw = vr - phi / (1 + z + z * z / 2 + z * z * z / 6) * (qi + qj) / (2 * r);
        n_limited += phi > 0.01 && phi < 0.99;
        n_faded += z > 0.01;
      }
      if (s.reconstruct && !s.receding) vw = std::max(std::min(vw, 0.0), cfg.av_reconstruct_cap * vr); // <= k vr
      if (s.av != AVType::None && !vnr && vw < 0 && (vr < 0 || s.receding)) {
        const double gbar = 0.5 * (fij * wi + fji * wj);
        const double sw = 0.5 * (RB[i] + RB[j]);
        const double al = 0.5 * (AL[i] + AL[j]) * sw, rbar = 0.5 * (Rrho[i] + Rrho[j]);
        double Pi;
        if (s.av == AVType::Monaghan97) Pi = -0.5 * al * (Rc[i] + Rc[j] - cfg.av_beta * vw) * vw / rbar;
        else {
          const double hb = 0.25 * (Hi + Hj), mu = hb * vw * r / (r2 + 0.01 * hb * hb);
          Pi = (-al * 0.5 * (Rc[i] + Rc[j]) * mu + cfg.av_beta * sw * mu * mu) / rbar;
        }
        F += mi * mj * Pi * gbar;
        dui += 0.5 * mj * Pi * gbar * vr;
      }
      for (int a = 0; a < D; ++a) Racc[D * i + a] -= F / mi * d[a] / r;
      Rdu[i] += dui;
    }
  }
  for (std::vector<double> *a : {&Racc, &Rdu, &RG, &RT, &Rlap, &RDa, &RR, &Rvcd, &Ramax}) sum_up(*a);
  MPI_Allreduce(MPI_IN_PLACE, &RdV, 1, MPI_DOUBLE, MPI_SUM, comm);
  sum_count(n_limited);
  sum_count(n_faded);

  auto rel = [](const std::vector<double> &a, const std::vector<double> &b) {
    double num = 0, den = 0;
    for (size_t k = 0; k < a.size(); ++k) num = std::max(num, std::fabs(a[k] - b[k])), den = std::max(den, std::fabs(b[k]));
    return den > 0 ? num / den : num;
  };
  EXPECT_LT(rel(grho, Rrho), 1e-12) << "density";
  EXPECT_LT(rel(ggh, Rgh), 1e-12) << "grad-h factor";
  EXPECT_LT(rel(gdiv, Rdiv), 1e-12) << "div v";
  if (D > 1) {
    EXPECT_LT(rel(gcurl, Rcurl), 1e-12) << "curl v";
  }
  if (s.reconstruct) { // the limiter and the close-pair fade must both be exercised
    EXPECT_GT(n_limited, N) << "the van Leer limiter is not exercised";
    EXPECT_GT(n_faded, N / 10) << "the close-pair fade is not exercised";
  }
  EXPECT_LT(rel(gacc, Racc), 1e-12) << "accelerations";
  EXPECT_LT(rel(gdu, Rdu), 1e-12) << "du/dt";
  if (disph) {
    EXPECT_LT(rel(gq, RQ), 1e-12) << "energy density q";
  }
  if (s.per_particle_alpha) { // Cullen-Dehnen gradient pass: grad v = D T^-1
    std::vector<double> Rgv(static_cast<size_t>(D) * D * N, 0.0);
    for (int i = 0; i < N; ++i) {
      double Ti[9];
      ASSERT_TRUE(invert_matrix(D, &RT[D * D * i], Ti));
      for (int a = 0; a < D; ++a)
        for (int b = 0; b < D; ++b)
          for (int c2 = 0; c2 < D; ++c2) Rgv[D * D * i + D * a + b] += RG[D * D * i + D * a + c2] * Ti[D * c2 + b];
    }
    EXPECT_LT(rel(ggv, Rgv), 1e-11) << "matrix-corrected velocity gradient";
    // the switch's local alpha from the reference sums (D a T^-1, R / rho, v_sig): exercises the
    // acceleration gradient, the limiter and the signal velocity of the gradient pass
    std::vector<double> Raloc(N);
    for (int i = 0; i < N; ++i) {
      double Ti[9], Ga[9] = {};
      ASSERT_TRUE(invert_matrix(D, &RT[D * D * i], Ti));
      for (int a = 0; a < D; ++a)
        for (int b = 0; b < D; ++b)
          for (int c2 = 0; c2 < D; ++c2) Ga[D * a + b] += RDa[D * D * i + D * a + c2] * Ti[D * c2 + b];
      Raloc[i] =
          cullen_dehnen_alpha_loc(D, &Rgv[D * D * i], Ga, RR[i] / Rrho[i], Rvcd[i], gH[i], cfg.av_alpha_max);
    }
    EXPECT_LT(rel(gather(vcd, 1), Rvcd), 1e-12) << "Cullen-Dehnen signal velocity";
    EXPECT_LT(rel(gather(aloc, 1), Raloc), 1e-9) << "Cullen-Dehnen local alpha";
    const long nz = std::count_if(Raloc.begin(), Raloc.end(), [](double a) { return a > 1e-6; });
    EXPECT_GT(nz, N / 10) << "the local alpha is not exercised";
  }
  if (s.ac == ACType::Sphenix) {
    EXPECT_LT(rel(glap, Rlap), 1e-12) << "Laplacian of u";
    EXPECT_EQ(rel(gather(amax, 1), Ramax), 0.0) << "largest neighbour alpha";
  }

  // Smoothing lengths vary (the test must exercise the per-particle H).
  const double hmin_f = *std::min_element(gH.begin(), gH.end()), hmax_f = *std::max_element(gH.begin(), gH.end());
  EXPECT_GT(hmax_f / hmin_f, 1.05);

  // One evaluation conserves momentum exactly in a periodic box (pair forces are antisymmetric).
  if (s.periodic) {
    double mom[3] = {0, 0, 0}, scale = 0;
    for (int i = 0; i < N; ++i)
      for (int a = 0; a < D; ++a) mom[a] += M[i] * gacc[D * i + a], scale += M[i] * std::fabs(gacc[D * i + a]);
    EXPECT_LT(std::sqrt(mom[0] * mom[0] + mom[1] * mom[1] + mom[2] * mom[2]) / scale, 1e-12) << "momentum";
    double dE = 0, Escale = 0; // energy: sum m (v.a + du/dt) = 0
    for (int i = 0; i < N; ++i) {
      double va = 0;
      for (int a = 0; a < D; ++a) va += V[3 * i + a] * gacc[D * i + a];
      dE += M[i] * (va + gdu[i]);
      Escale += M[i] * (std::fabs(va) + std::fabs(gdu[i]));
    }
    dE += Pb * RdV; // the work against the ambient pressure, P_b dV/dt
    EXPECT_LT(std::fabs(dE) / Escale, 1e-12) << "energy rate";
  }
}

template <int D> void run_all(const CaseSetup &s) {
  dispatch_kernel<D>(s.kernel, [&](auto tag) {
    using K = typename decltype(tag)::type;
    run_case<D, K>(s);
  });
}

} // namespace

/// The viscosity of a case: a form, and for Monaghan-97 and Monaghan-Gingold optionally on velocities
/// reconstructed to the pair midpoint (-av_reconstruct linear_approaching or linear).
enum class Visc { None, Monaghan97, MonaghanGingold, VNR, Monaghan97Approaching, MonaghanGingoldApproaching,
                  Monaghan97Linear, MonaghanGingoldLinear };
constexpr bool kPeriodic = true, kWalls = false, kAlphaPass = true, kFixedAlpha = false;
/// One case of the production loops against the direct sum.
struct Case {
  int dim;
  KernelType kernel;
  bool periodic;
  Visc visc;
  Formulation form;
  ACType ac;
  bool alpha; // per-particle alpha and the Cullen-Dehnen gradient pass
  double ambient;
  GradientType grad;
};
std::ostream &operator<<(std::ostream &o, const Case &c) { // names the failing case in gtest's output
  return o << "dim " << c.dim << " kernel " << static_cast<int>(c.kernel) << (c.periodic ? " periodic" : " walls")
           << " visc " << static_cast<int>(c.visc) << " form " << static_cast<int>(c.form) << " ac "
           << static_cast<int>(c.ac) << (c.alpha ? " alpha" : "") << " ambient " << c.ambient << " grad "
           << static_cast<int>(c.grad);
}

class BruteForce : public ::testing::TestWithParam<Case> {};

TEST_P(BruteForce, ProductionLoopsMatchDirectSum) {
  const Case c = GetParam();
  const bool m97 = c.visc == Visc::Monaghan97Approaching || c.visc == Visc::Monaghan97Linear;
  const bool mg = c.visc == Visc::MonaghanGingoldApproaching || c.visc == Visc::MonaghanGingoldLinear;
  const AVType type = m97 ? AVType::Monaghan97
                      : mg ? AVType::MonaghanGingold
                      : c.visc == Visc::None ? AVType::None
                      : c.visc == Visc::Monaghan97 ? AVType::Monaghan97
                      : c.visc == Visc::MonaghanGingold ? AVType::MonaghanGingold
                                                         : AVType::VNR;
  const bool linear = c.visc == Visc::Monaghan97Linear || c.visc == Visc::MonaghanGingoldLinear;
  CaseSetup s{c.kernel, c.periodic, type, c.form, c.ac, c.alpha, c.ambient, c.grad, m97 || mg, linear};
  if (c.dim == 1) run_all<1>(s);
  else if (c.dim == 2) run_all<2>(s);
  else run_all<3>(s);
}

INSTANTIATE_TEST_SUITE_P(
    AllDims, BruteForce,
    // Case{dimension, kernel, boundary, viscosity, formulation, conduction, alpha, ambient pressure, gradient}
    ::testing::Values(Case{1, KernelType::M4, kPeriodic, Visc::Monaghan97, Formulation::SSPH, ACType::None, kFixedAlpha, 0.0, GradientType::Kernel}, Case{1, KernelType::WendlandC4, kWalls, Visc::MonaghanGingold, Formulation::SSPH, ACType::None, kFixedAlpha, 0.0, GradientType::Kernel},
                      Case{1, KernelType::M6, kPeriodic, Visc::None, Formulation::SSPH, ACType::None, kFixedAlpha, 0.0, GradientType::Kernel}, Case{2, KernelType::M4, kPeriodic, Visc::Monaghan97, Formulation::SSPH, ACType::None, kFixedAlpha, 0.0, GradientType::Kernel},
                      Case{2, KernelType::WendlandC4, kWalls, Visc::Monaghan97, Formulation::SSPH, ACType::None, kFixedAlpha, 0.0, GradientType::Kernel}, Case{2, KernelType::WendlandC6, kPeriodic, Visc::MonaghanGingold, Formulation::SSPH, ACType::None, kFixedAlpha, 0.0, GradientType::Kernel},
                      Case{3, KernelType::M4, kPeriodic, Visc::Monaghan97, Formulation::SSPH, ACType::None, kFixedAlpha, 0.0, GradientType::Kernel}, Case{3, KernelType::WendlandC2, kWalls, Visc::MonaghanGingold, Formulation::SSPH, ACType::None, kFixedAlpha, 0.0, GradientType::Kernel},
                      Case{3, KernelType::M6, kPeriodic, Visc::Monaghan97, Formulation::SSPH, ACType::None, kFixedAlpha, 0.0, GradientType::Kernel}, Case{3, KernelType::M4, kWalls, Visc::Monaghan97, Formulation::SSPH, ACType::None, kFixedAlpha, 0.0, GradientType::Kernel},
                      // DISPH, conduction, per-particle alpha and the Cullen-Dehnen gradient pass
                      Case{1, KernelType::M4, kPeriodic, Visc::Monaghan97, Formulation::DISPH, ACType::Price08, kFixedAlpha, 0.0, GradientType::Kernel}, Case{2, KernelType::M4, kPeriodic, Visc::Monaghan97, Formulation::DISPH, ACType::Sphenix, kAlphaPass, 0.0, GradientType::Kernel},
                      Case{2, KernelType::WendlandC4, kWalls, Visc::MonaghanGingold, Formulation::SSPH, ACType::Sphenix, kAlphaPass, 0.0, GradientType::Kernel}, Case{3, KernelType::M4, kPeriodic, Visc::Monaghan97, Formulation::DISPH, ACType::None, kAlphaPass, 0.0, GradientType::Kernel},
                      Case{3, KernelType::WendlandC4, kWalls, Visc::Monaghan97, Formulation::SSPH, ACType::Price08, kFixedAlpha, 0.0, GradientType::Kernel}, Case{3, KernelType::M4, kPeriodic, Visc::Monaghan97, Formulation::SSPH, ACType::Sphenix, kAlphaPass, 0.0, GradientType::Kernel},
                      // SPHENIX conduction without the Cullen-Dehnen terms (periodic, walls)
                      Case{2, KernelType::M4, kPeriodic, Visc::Monaghan97, Formulation::SSPH, ACType::Sphenix, kFixedAlpha, 0.0, GradientType::Kernel}, Case{3, KernelType::WendlandC4, kWalls, Visc::Monaghan97, Formulation::DISPH, ACType::Sphenix, kFixedAlpha, 0.0, GradientType::Kernel},
                      // ambient pressure (SSPH and DISPH, periodic and between walls)
                      Case{2, KernelType::M4, kPeriodic, Visc::Monaghan97, Formulation::SSPH, ACType::None, kFixedAlpha, 0.9, GradientType::Kernel}, Case{2, KernelType::WendlandC4, kWalls, Visc::Monaghan97, Formulation::DISPH, ACType::None, kFixedAlpha, 0.5, GradientType::Kernel},
                      Case{3, KernelType::M4, kPeriodic, Visc::Monaghan97, Formulation::DISPH, ACType::None, kAlphaPass, 0.7, GradientType::Kernel}, Case{1, KernelType::M4, kPeriodic, Visc::MonaghanGingold, Formulation::SSPH, ACType::Price08, kFixedAlpha, 1.3, GradientType::Kernel},
                      // corrected kernel gradients (periodic and walls, SSPH and DISPH, with the CD gradient pass)
                      Case{1, KernelType::M4, kPeriodic, Visc::Monaghan97, Formulation::SSPH, ACType::None, kFixedAlpha, 0.0, GradientType::Corrected}, Case{2, KernelType::M4, kPeriodic, Visc::Monaghan97, Formulation::SSPH, ACType::None, kFixedAlpha, 0.0, GradientType::Corrected},
                      Case{2, KernelType::WendlandC4, kWalls, Visc::Monaghan97, Formulation::DISPH, ACType::None, kAlphaPass, 0.0, GradientType::Corrected}, Case{3, KernelType::M4, kPeriodic, Visc::Monaghan97, Formulation::SSPH, ACType::Price08, kFixedAlpha, 0.0, GradientType::CorrectedCentral},
                      Case{3, KernelType::WendlandC4, kWalls, Visc::MonaghanGingold, Formulation::DISPH, ACType::None, kFixedAlpha, 0.0, GradientType::Corrected}, Case{2, KernelType::WendlandC6, kWalls, Visc::Monaghan97, Formulation::SSPH, ACType::None, kAlphaPass, 0.0, GradientType::CorrectedCentral},
                      // von Neumann-Richtmyer viscosity (-av_type vnr): Balsara and per-particle alpha, walls,
                      // DISPH, conduction, with the corrected gradient
                      Case{1, KernelType::M4, kPeriodic, Visc::VNR, Formulation::SSPH, ACType::Price08, kFixedAlpha, 0.0, GradientType::Kernel}, Case{2, KernelType::M4, kPeriodic, Visc::VNR, Formulation::SSPH, ACType::None, kFixedAlpha, 0.0, GradientType::Kernel},
                      Case{2, KernelType::WendlandC4, kWalls, Visc::VNR, Formulation::DISPH, ACType::None, kAlphaPass, 0.0, GradientType::Kernel}, Case{3, KernelType::M4, kPeriodic, Visc::VNR, Formulation::DISPH, ACType::Sphenix, kAlphaPass, 0.0, GradientType::Kernel},
                      Case{3, KernelType::WendlandC4, kWalls, Visc::VNR, Formulation::SSPH, ACType::None, kFixedAlpha, 0.0, GradientType::Corrected},
                      // -av_reconstruct linear: periodic and walls (mirror gradients), mg, DISPH, the CD
                      // switch's alpha, SPHENIX conduction
                      Case{1, KernelType::M4, kPeriodic, Visc::Monaghan97Approaching, Formulation::SSPH, ACType::None, kFixedAlpha, 0.0, GradientType::Kernel}, Case{2, KernelType::M4, kPeriodic, Visc::Monaghan97Approaching, Formulation::SSPH, ACType::None, kFixedAlpha, 0.0, GradientType::Kernel},
                      Case{2, KernelType::WendlandC4, kWalls, Visc::MonaghanGingoldApproaching, Formulation::DISPH, ACType::None, kAlphaPass, 0.0, GradientType::Kernel}, Case{3, KernelType::M4, kPeriodic, Visc::Monaghan97Approaching, Formulation::DISPH, ACType::Sphenix, kAlphaPass, 0.0, GradientType::Kernel},
                      Case{3, KernelType::WendlandC4, kWalls, Visc::Monaghan97Approaching, Formulation::SSPH, ACType::None, kFixedAlpha, 0.0, GradientType::Kernel}, Case{2, KernelType::WendlandC6, kWalls, Visc::Monaghan97Approaching, Formulation::SSPH, ACType::Sphenix, kFixedAlpha, 0.0, GradientType::Kernel},
                      Case{2, KernelType::M4, kPeriodic, Visc::Monaghan97Linear, Formulation::SSPH, ACType::None, kFixedAlpha, 0.0, GradientType::Kernel}, Case{3, KernelType::WendlandC4, kWalls, Visc::MonaghanGingoldLinear, Formulation::DISPH, ACType::None, kAlphaPass, 0.0, GradientType::Kernel}));
