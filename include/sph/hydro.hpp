#pragma once
// The SPH right-hand side (DESIGN §3): wrap -> halo -> cell-sorted frame -> density pass (h by
// Newton) -> derived-field halo update -> [gradient pass] -> symmetric force pass -> time-step
// estimate. Hydro<D> drives one evaluation; the frame it owns (hydro_frame.hpp) and the passes over it
// (hydro_passes.hpp) do the work. It also builds the velocity separation's operator S on that frame.
// Templated on the dimension; the kernel is a compile-time parameter of the passes.
#include <algorithm>
#include <cstdint>
#include <vector>

#include "sph/config.hpp"
#include "sph/domain.hpp"
#include "sph/halo.hpp"
#include "sph/hydro_passes.hpp"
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
  /// Block time steps (TS kdk_block): evaluate only the owned particles with active[i] != 0. The
  /// others keep the support radius, density, grad-h factor, div v, |curl v|, neighbour count and
  /// (DISPH) energy density of their last evaluation, read from the HydroOutput fields, which must
  /// then all be given; their pressure and sound speed follow from that density and their u here.
  /// Only pairs with an active particle are evaluated, and only active particles' results are
  /// defined. nullptr: every particle.
  const char *active = nullptr;
  /// With active: the time since each particle's last evaluation, over which an inactive particle's
  /// support radius and density are predicted from its div v (GADGET-2's prediction). nullptr: none.
  const double *since = nullptr;
};

/// Where an evaluation writes its results (owned order). Optional fields may be nullptr.
struct HydroOutput {
  double *accel = nullptr; // dim*n
  double *dudt = nullptr;  // n
  double *rho = nullptr, *P = nullptr, *c = nullptr, *gradh = nullptr, *div_v = nullptr, *curl_v = nullptr,
         *v_signal = nullptr, *balsara = nullptr, *neighbours = nullptr;
  double *energy_density = nullptr; // q (DISPH)
  double *dt_particle = nullptr;    // each (active) particle's own bound: min of the CFL, energy, force criteria
  // Gradient pass (switches that need it): matrix-corrected grad v (dim*dim, row a = d v_a / d x_b),
  // Cullen-Dehnen alpha_loc and its signal velocity, compression indicator and Mach number,
  // Laplacian of u and the largest neighbour alpha (SPHENIX conduction).
  double *grad_v = nullptr, *alpha_loc = nullptr, *vsig_cd = nullptr, *comp_indicator = nullptr,
         *comp_mach = nullptr, *laplace_u = nullptr, *alpha_max_ngb = nullptr;
};



template <int D> class Hydro {
public:
  Hydro(const Config &cfg, const Box &box, Domain &domain)
      : cfg_(cfg), f_(cfg, box, domain), density_(cfg, f_), gradient_(cfg, f_), force_(cfg, f_) {}
  /// Evaluates accelerations and du/dt for the owned particles (collective).
  PetscErrorCode evaluate(const HydroState &in, HydroOutput &out);
  const HydroStats &stats() const { return f_.stats_; }
  simd::Path simd_path() const { return f_.select_.path; }
  /// Saves and restores what an evaluation leaves behind for the next step (the time-step bounds
  /// and the halo bound), so that an evaluation for output does not change the run (restart).
  struct Memo {
    HydroStats stats;
    double r_cut = 0;
  };
  Memo memo() const { return {f_.stats_, f_.r_cut_}; }
  void recall(const Memo &m) { f_.stats_ = m.stats, f_.r_cut_ = m.r_cut; }
  /// The E0 error of the last evaluation's arrangement (the disorder measure): per owned particle i,
  /// H_i |sum_j (m_j / rho_j) grad_i W(r_ij, H_i)|, which vanishes on a perfect lattice and measures the
  /// kernel-gradient error a disordered one leaves (Read, Hayfield & Agertz 2010, their E0).
  void e0_errors(std::vector<double> &e0) const;
  /// Per owned particle of the last evaluation: g = sum_j V_j grad_i W(r_ij, H_i) (dim values) and, with
  /// fields, the kernel gradients sum_j V_j (phi_j - phi_i) grad_i W of u (dim) and of each velocity
  /// component (dim x dim, row a: grad v_a): what -sph_regularise shift moves the particles and
  /// corrects their fields with.
  void kernel_sums(std::vector<double> &out, bool fields) const;
  /// Per owned particle of the last evaluation: the smallest value[j] over the partners j in its
  /// partner lists (value in owned order, sent to the ghosts; +inf without partners). After an
  /// evaluation of an active subset it covers every partner of an active particle and the active
  /// partners of an inactive one (collective): the block time steps' limiter.
  PetscErrorCode neighbour_min(const double *value, double *out);
  /// Test hook: an active-subset evaluation's frame holds every particle instead of those that can
  /// pair with an active one (the results must not change).
  void set_frame_everything(bool all) { f_.frame_everything_ = all; }
  /// Upper bound of the support radius for the next evaluation.
  double r_cut() const { return f_.r_cut_; }
  void set_r_cut(double r) { f_.r_cut_ = r; }
  /// How far an owned particle may stray outside its subdomain before it must migrate; the ghost
  /// depth is r_cut + skin. Zero on a single rank, where positions are simply wrapped.
  double skin() const { return f_.skin(); }
  /// An owned particle may have drifted beyond the subdomain by more than the skin within a step
  /// (fast bulk flow, large steps): the halo then grows by that overhang, so every pair is seen.
  double halo_depth() const { return f_.halo_depth(); }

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
  /// The frame's cell ranges (the unit tests walk the cell pairs as the passes do).
  template <class Visit> void for_each_cell_run(Visit &&visit) const { f_.for_each_cell_run(visit); }
  int cell_start(int c) const { return f_.cell_start_[c]; }
  int cell_owned(int c) const { return f_.cell_owned_[c]; }

private:
  PetscErrorCode ii_to_frame(const double *owned, std::vector<double> &frame);
  PetscErrorCode finish_evaluation(const HydroState &in, HydroOutput &out);
  /// The derived fields of frame particle k into the owned index i of out (its support radius into H).
  void write_owned(int k, int i, const HydroOutput &out, double *H) const;
  std::vector<int> ii_i_, ii_j_;        // pairs of frame indices (each once, at least one owned)
  std::vector<double> ii_a_, ii_w0_;    // W(r_ij, Hbar_ij); W(0, H_k) per frame particle
  std::vector<double> ii_rt_, ii_g_;    // rho~ and w / rho~^2 per frame particle (ghosts exchanged)
  std::vector<double> ii_gid_;          // global state index per frame particle
  std::vector<double> ii_w_, ii_fa_, ii_fb_, ii_tmp_, ii_s_;
  std::vector<double> nmin_v_, nmin_m_; // neighbour_min's scratch
  bool ii_owned(int k) const { return f_.raw_of_[k] < f_.n_own_; }
  const Config &cfg_;
  HydroFrame<D> f_;
  DensityPass<D> density_;
  GradientPass<D> gradient_;
  ForcePass<D> force_;
};

} // namespace sph
