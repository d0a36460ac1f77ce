#pragma once
// The frame the SPH passes share (hydro_impl.hpp): the owned particles and their halo and mirror ghosts
// sorted by cell into structure-of-arrays fields, the cell grid, the partner lists, the per-particle
// factors and accumulators of the passes, the halo exchanges, and the evaluation's counters. Its data
// is public to the passes (DensityPass, GradientPass, ForcePass in hydro_passes.hpp) and to Hydro, which
// owns it; nothing outside the hydrodynamics sees it.
#include <algorithm>
#include <vector>

#include "sph/active_region.hpp"
#include "sph/config.hpp"
#include "sph/domain.hpp"
#include "sph/halo.hpp"
#include "sph/simd.hpp"

namespace sph {

struct HydroState;
struct HydroOutput;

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

template <int D> class HydroFrame {
public:
  HydroFrame(const Config &cfg, const Box &box, Domain &domain)
      : cfg_(cfg), box_(box), dom_(domain), select_(simd::pair_select(D, cfg.simd)) {}
  /// Copies the owned particles of `in` into the raw list (positions wrapped to this rank's side).
  PetscErrorCode load_owned(const HydroState &in);
  /// Adds the halo and mirror ghosts and sorts everything by cell into the frame.
  PetscErrorCode build_frame(const HydroState &in);
  /// Ghosts receive their owners' derived fields (density, pressure, ... of the density pass).
  PetscErrorCode exchange_derived();
  /// Ghosts receive the corrected-gradient normals (matrix-corrected pass).
  PetscErrorCode exchange_normals();
  template <class Sign> PetscErrorCode send_to_ghosts(std::vector<double> *f, int nc, Sign &&sign);
  /// Visits every cell a with the frame ranges of the partner cells of its half stencil (each cell
  /// pair once, chosen by per-cell Hmax): visit(a, ranges for owned i, owned-only ranges for ghost i).
  /// The self pair is not among the ranges.
  template <class Visit> void for_each_cell_run(Visit &&visit) const;
  void cell_of(int k, int cell[3]) const;
  template <class Unused> void build_neighbour_lists(const std::vector<double> &H2);
  void wrap(double *x) const;
  double skin_fraction() const { return dom_.size > 1 ? cfg_.halo_skin : 0.0; }
  double skin() const { return skin_fraction() * r_cut_; }
  double halo_depth() const { return r_cut_ + std::max(skin(), overhang_); }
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
  int n_extra_ = 1, extra_alphaD_ = -1, extra_accel_ = -1, extra_pv_ = -1, extra_active_ = -1;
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
  // Block time steps (HydroState::active): each frame particle's activity (ghosts from their owners),
  // its prefix sums (a frame range holds an active particle iff they differ), and the inactive owned
  // particles' stored density-pass results (owned order)
  std::vector<unsigned char> fact_;
  std::vector<int> fact_sum_;
  std::vector<int> fcell_, cell_act_own_, cell_act_ghost_; // each one's cell; each cell's active owned, ghosts
  const HydroOutput *stored_ = nullptr;
  const double *since_ = nullptr; // (owned order) the time since each one's last evaluation
  void sort_into_cells(int nc);
  /// Keeps only the owned particles that can be in a pair with an active one (collective).
  PetscErrorCode select_near_active(const HydroState &in, bool full);
  PetscErrorCode active_outgrew(bool *outgrew);
  ActiveRegion region_;
  bool frame_everything_ = false; // the test hook -test_block_frame: no selection
  std::vector<double> select_H_;
  std::vector<int> own_idx_; // the state's index of each owned frame particle (when selected_)
  bool selected_ = false;
  int n_in_ = 0;             // owned particles handed in
  int owned_index(int q) const { return selected_ ? own_idx_[q] : q; }
  bool active_mode() const { return extra_active_ >= 0; }
  bool any_active(int j0, int j1) const { return fact_sum_[j1] > fact_sum_[j0]; }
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
  std::vector<int> scratch_i_, scratch_j_, scratch_k_; // per-evaluation scratch kept to avoid page-fault churn
  std::vector<double> scratch_d_;
};

} // namespace sph
