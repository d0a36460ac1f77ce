#pragma once
// The SPH right-hand side (DESIGN §3): wrap -> halo -> cell-sorted frame -> density pass (h by
// Newton) -> derived-field halo update -> symmetric force pass -> time-step estimate.
// Templated on the dimension; the kernel is a compile-time parameter of the passes.
#include <algorithm>
#include <cstdint>
#include <vector>

#include "sph/config.hpp"
#include "sph/domain.hpp"
#include "sph/halo.hpp"
#include "sph/simd.hpp"

#include <petscmat.h>

namespace sph {

/// Owned-particle state handed to an evaluation (pointers of length n, vectors interleaved by dim).
struct HydroState {
  int n = 0;
  const double *x = nullptr, *v = nullptr, *u = nullptr, *m = nullptr;
  const double *alpha = nullptr; // per-particle viscosity alpha, or nullptr for the constant
  const double *alpha_diff = nullptr; // per-particle conduction alpha_D (SPHENIX conduction)
  const double *accel_prev = nullptr; // dim*n, last accelerations (Cullen-Dehnen d(div v)/dt)
  const double *particle_v = nullptr; // dim*n, II particle velocities V: compression work along their paths
  double *H = nullptr;           // in: guess of the support radius; out: converged value
};

/// Where an evaluation writes its results (owned order). Optional fields may be nullptr.
struct HydroOutput {
  double *accel = nullptr; // dim*n
  double *dudt = nullptr;  // n
  double *rho = nullptr, *P = nullptr, *c = nullptr, *gradh = nullptr, *div_v = nullptr, *curl_v = nullptr,
         *v_signal = nullptr, *balsara = nullptr, *neighbours = nullptr;
  double *energy_density = nullptr; // q (DISPH)
  // Gradient pass (switches that need it): matrix-corrected grad v (dim*dim, row a = d v_a / d x_b),
  // Cullen-Dehnen alpha_loc and its signal velocity, compression indicator and Mach number,
  // Laplacian of u and the largest neighbour alpha (SPHENIX conduction).
  double *grad_v = nullptr, *alpha_loc = nullptr, *vsig_cd = nullptr, *comp_indicator = nullptr,
         *comp_mach = nullptr, *laplace_u = nullptr, *alpha_max_ngb = nullptr;
};

/// Counters of the last evaluation (local unless stated).
struct HydroStats {
  double dt_cfl = 0;          // global minimum of 2 C H / v_sig
  double dt_energy = 0;       // global minimum of C_u u / |du/dt| (cooling particles)
  double dt_force = 0;        // global minimum of C_a sqrt(h / |a|)
  double dt_local_min[3] = {0, 0, 0}; // this rank's minima of the cfl, energy and force bounds
  int dt_argmin[3] = {-1, -1, -1};    // owned index of the particle that sets each (or -1)
  double neighbours_mean = 0; // global mean number of neighbours inside H (self included)
  double neighbours_min = 0, neighbours_max = 0;
  double H_max = 0;           // global
  double r_cut = 0;           // halo depth used
  long long pairs = 0;        // force pairs evaluated (local)
  long long density_candidates = 0;
  long long density_redo = 0; // particles whose guessed H needed the one-sided Newton path
  long long h_capped = 0; // owned particles held at -sph_h_max with fewer neighbours than targeted (local)
  int ghosts = 0, mirrors = 0;
  int halo_retries = 0;
  bool lists_rebuilt = false; // the force pass rebuilt the partner lists (support radii outgrew the skin)
  double bytes_halo = 0;
};

/// The pair-viscosity forms the force loop is compiled for, one instantiation each: none, Monaghan
/// (1997) with its signal velocity (METHODS §4.2), Monaghan-Gingold (§4.1), Monaghan-97 along the
/// compression axes (the compression switch's -av_directional), von Neumann-Richtmyer-Landshoff (a bulk
/// viscous pressure, -av_type vnr), and Monaghan-97 or Monaghan-Gingold on velocities reconstructed to
/// the pair midpoint (-av_reconstruct).
enum class PairViscosity { None, Monaghan97, MonaghanGingold, Directional, VNR, ReconstructedM97, ReconstructedMG };
/// The conduction forms of the force loop: none, Price (2008), SPHENIX (Borrow et al. 2022).
enum class PairConduction { None, Price08, Sphenix };

template <int D> class Hydro {
public:
  Hydro(const Config &cfg, const Box &box, Domain &domain);
  /// Evaluates accelerations and du/dt for the owned particles (collective).
  PetscErrorCode evaluate(const HydroState &in, HydroOutput &out);
  const HydroStats &stats() const { return stats_; }
  simd::Path simd_path() const { return select_.path; }
  /// Saves and restores what an evaluation leaves behind for the next step (the time-step bounds
  /// and the halo bound), so that an evaluation for output does not change the run (restart).
  struct Memo {
    HydroStats stats;
    double r_cut = 0;
  };
  Memo memo() const { return {stats_, r_cut_}; }
  void recall(const Memo &m) { stats_ = m.stats, r_cut_ = m.r_cut; }
  /// Upper bound of the support radius for the next evaluation.
  double r_cut() const { return r_cut_; }
  void set_r_cut(double r) { r_cut_ = r; }
  /// How far an owned particle may stray outside its subdomain before it must migrate; the ghost
  /// depth is r_cut + skin. Zero on a single rank, where positions are simply wrapped.
  double skin() const { return skin_fraction() * r_cut_; }
  /// An owned particle may have drifted beyond the subdomain by more than the skin within a step
  /// (fast bulk flow, large steps): the halo then grows by that overhang, so every pair is seen.
  double halo_depth() const { return r_cut_ + std::max(skin(), overhang_); }

  // --- Imaeda-Inutsuka velocity separation (METHODS §5.2, §5.4): the smoothing operator
  // S_ij = m_j W(r_ij, Hbar_ij) / rho~_i, Hbar_ij = (H_i + H_j)/2, rho~_i = sum_j m_j W(r_ij, Hbar_ij),
  // on a frame of the state (x, H) of `in` (owned particles plus halo ghosts). Vectors are scalar
  // fields over the owned particles (one velocity component at a time).
  PetscErrorCode ii_setup(const HydroState &in);
  const std::vector<double> &ii_weights() const { return ii_w_; } // w_i = m_i / rho~_i
  PetscErrorCode ii_S(const double *v, double *y);  // y = S v
  PetscErrorCode ii_ST(const double *z, double *y); // y = S^T z
  /// y = (S^T W S + lambda W) v, W = diag(w)
  PetscErrorCode ii_normal(const double *v, double *y, double lambda) { return ii_normal(v, y, lambda, nullptr); }
  /// The same with a weight lambda_i per owned particle (lam; nullptr: lambda everywhere).
  PetscErrorCode ii_normal(const double *v, double *y, double lambda, const double *lam);
  /// The diagonal of S^T W S + lambda W.
  void ii_normal_diagonal(double lambda, double *d, const double *lam = nullptr) const;
  /// S as an assembled MPIAIJ matrix (rows: owned particles in state order), or with dof > 1 the
  /// interlaced (S + shift I) (x) I_dof acting on dof-component vectors.
  PetscErrorCode ii_assemble(MPI_Comm comm, Mat *S, int dof = 1, double shift = 0.0,
                             const double *shifts = nullptr) const; // shifts: per owned particle, replaces shift
  long long ii_pairs() const { return static_cast<long long>(ii_a_.size()); }

private:
  PetscErrorCode ii_to_frame(const double *owned, std::vector<double> &frame);
  std::vector<int> ii_i_, ii_j_;        // pairs of frame indices (each once, at least one owned)
  std::vector<double> ii_a_, ii_w0_;    // W(r_ij, Hbar_ij); W(0, H_k) per frame particle
  std::vector<double> ii_rt_, ii_g_;    // rho~ and w / rho~^2 per frame particle (ghosts exchanged)
  std::vector<double> ii_gid_;          // global state index per frame particle
  std::vector<double> ii_w_, ii_fa_, ii_fb_, ii_tmp_, ii_s_;
  bool ii_owned(int k) const { return raw_of_[k] < n_own_; }

  PetscErrorCode load_owned(const HydroState &in);
  PetscErrorCode build_frame(const HydroState &in);
  PetscErrorCode exchange_derived();
  void equation_of_state();
  template <class K> PetscErrorCode density_pass(double *need);
  /// One-sided Newton for particle k. Candidates come from the partner lists l1 (its own) and l2
  /// (transposed), complete within R_known, or, without lists or beyond R_known, from the cells.
  template <class K>
  void density_particle(int k, double *need, const int *l1 = nullptr, int n1 = 0, const int *l2 = nullptr,
                        int n2 = 0, double R_known = 0);
  template <class K, bool DI> void density_pairs(int i, const int *list, int n);
  template <class K> void finish_density(int k, double H, bool capped);
  template <class K> void force_pass();
  template <class K, PairViscosity AV, PairConduction AC, bool DI> void force_pairs(int i, const int *list, int n);
  template <class K, bool DI> void particle_work_pairs(int i, const int *list, int n);
  template <class K, bool DI> void ambient_pairs(int i, const int *list, int n);
  template <class K, bool DI, bool CENTRAL> void corrected_pairs(int i, const int *list, int n);
  PetscErrorCode finish_correction();
  /// Pair geometry of the extra pair passes: x_i - x_j, 1/r and dW/dr at both supports.
  struct PairFrame {
    const double *x0, *x1, *x2, *invH, *dWf;
  };
  PairFrame pair_frame() const {
    return {fx_[0].data(), fx_[D > 1 ? 1 : 0].data(), fx_[D > 2 ? 2 : 0].data(), finvH_.data(), fdWf_.data()};
  }
  struct PairKernel {
    double dx0, dx1, dx2, rinv, wi, wj;
  };
  template <class K> static PairKernel pair_kernel(const PairFrame &f, int i, int j);
  template <class K> void gradient_pass();
  template <class K, int MODE> void gradient_pairs(int i, const int *list, int n);
  template <class K> void moment_pairs(int i, const int *list, int n);
  void finish_gradients(int k, HydroOutput &out, int owned_index);
  PetscErrorCode exchange_normals();
  template <class Sign> PetscErrorCode send_to_ghosts(std::vector<double> *f, int nc, Sign &&sign);

public:
  /// Visits every cell a with the frame ranges of the partner cells of its half stencil (each cell
  /// pair once, chosen by per-cell Hmax): visit(a, ranges for owned i, owned-only ranges for ghost i).
  /// The self pair is not among the ranges.
  template <class Visit> void for_each_cell_run(Visit &&visit) const;
  int cell_start(int c) const { return cell_start_[c]; }
  int cell_owned(int c) const { return cell_owned_[c]; }

private:
  void cell_of(int k, int cell[3]) const;
  template <class Unused> void build_neighbour_lists(const std::vector<double> &H2);
  void wrap(double *x) const;
  double skin_fraction() const { return dom_.size > 1 ? cfg_.halo_skin : 0.0; }

  const Config &cfg_;
  Box box_;
  Domain &dom_;
  simd::PairSelect select_; // the pair-selection kernels of -sph_simd
  Halo halo_;
  double r_cut_ = 0;
  double overhang_ = 0; // largest distance of an owned particle outside its subdomain (all ranks)
  HydroStats stats_;

  // Raw (unsorted) particle list of one evaluation: [owned | halo ghosts | mirror ghosts].
  int n_own_ = 0, n_raw_ = 0;
  std::vector<double> raw_x_, raw_v_, raw_m_, raw_u_, raw_H_;
  std::vector<double> raw_extra_; // n_extra_ per particle: alpha, [alpha_D], [previous acceleration]
  int n_extra_ = 1, extra_alphaD_ = -1, extra_accel_ = -1, extra_pv_ = -1;
  std::vector<int> mirror_source_; // raw index of each mirror ghost's source
  std::vector<int> mirror_axes_;   // bit mask of the axes each mirror ghost is reflected across
  std::vector<double> recv_;

  // Cell grid over the extended subdomain.
  double grid_lo_[3] = {0, 0, 0}, cell_edge_[3] = {1, 1, 1};
  int ncell_[3] = {1, 1, 1};
  std::vector<int> cell_start_, cell_owned_; // start of each cell; number of owned particles in it
  std::vector<double> cell_Hmax_;

  // Frame: particles sorted by cell (owned first within each cell), structure of arrays.
  std::vector<int> raw_of_, frame_of_;
  std::vector<double> fx_[D], fv_[D], fm_, fu_, fH_, falpha_;
  std::vector<double> frho_, fP_, fc_, fgradh_, fbalsara_, fdiv_, fcurl_, fngb_;
  std::vector<double> facc_[D], fdudt_, fvsig_;
  // per-particle precomputed factors and density-pass accumulators; X is the formulation's weight
  // (m for SSPH, U = m u for DISPH), A its pressure factor (P/rho^2, or (gamma-1) u / q)
  std::vector<double> fH2_, finvH_, fdWf_, fA_, finvm_, fX_, finvX_, fq_, falphaD_, fap_[D], fn1_[D], fpv_[D];
  std::vector<double> fQ_; // -av_type vnr: each particle's viscous pressure over rho^2
  // -av_reconstruct linear: the symmetric part of each particle's velocity gradient (upper triangle,
  // row by row) and its mean spacing (m / rho)^(1/D)
  std::vector<double> fGs_[D * (D + 1) / 2], fspc_;
  std::vector<double> fB_; // -eos_ambient_pressure: each particle's coefficient A P_b / P (SSPH P_b / rho^2)
  std::vector<double> sS_, sSq_, sRho_, sDrho_, sDiv_, sCurl_[3], sCount_, sU_, sdU_;
  // gradient-pass accumulators, one record of grad_stride_ doubles per frame particle (a pair's
  // contributions to its partner land in one record, not in as many arrays): D v (D x D), T (upper
  // triangle), R, the Laplacian of u, the CD signal velocity, the largest neighbour alpha and, for
  // Cullen-Dehnen only, D a (D x D)
  static constexpr int kGDv = 0, kGT = D * D, kGR = 2 * D * D, kGLap = kGR + 1, kGVs = kGR + 2,
                       kGAm = kGR + 3, kGDa = kGR + 4;
  std::vector<double> grad_acc_;
  int grad_stride_ = kGDa;
  // -sph_gradient corrected: moment matrix M_i = -sum_j V_j x_ij x_ij^T W'_ij / r (H_i) (V = m / rho,
  // DISPH U / q) and its
  // inverse L_i (identity where M is near-singular), per frame particle (ghosts by exchange)
  std::vector<double> gM_[D * D], fL_[D * D], fvol_;
  // need_gradients_: a gradient pass with finish_gradients (a switch, SPHENIX conduction or vnr)
  bool need_gradients_ = false, lists_final_ = false;
  void ensure_lists();
  void lists_at_support();
  std::vector<int> gather_idx_;
  std::vector<double> gather_r_, vsig_buf_;
  std::vector<double> pair_buf_; // a pair loop's per-pair partner terms, scattered after the loop
  std::vector<int> nbr_start_, nbr_list_;
  std::vector<double> fHguess_;
  std::vector<int> redo_, slot_, rev_start_, rev_list_;
  std::vector<int> scratch_i_, scratch_j_; // per-evaluation scratch kept to avoid page-fault churn
  std::vector<double> scratch_d_;
};

} // namespace sph
