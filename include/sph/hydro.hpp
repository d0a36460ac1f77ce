#pragma once
// The SPH right-hand side (DESIGN §3): wrap -> halo -> cell-sorted frame -> density pass (h by
// Newton) -> derived-field halo update -> symmetric force pass -> time-step estimate.
// Templated on the dimension; the kernel is a compile-time parameter of the passes.
#include <cstdint>
#include <vector>

#include "sph/config.hpp"
#include "sph/domain.hpp"
#include "sph/halo.hpp"

namespace sph {

/// Owned-particle state handed to an evaluation (pointers of length n, vectors interleaved by dim).
struct HydroState {
  int n = 0;
  const double *x = nullptr, *v = nullptr, *u = nullptr, *m = nullptr;
  const double *alpha = nullptr; // per-particle viscosity alpha, or nullptr for the constant
  double *H = nullptr;           // in: guess of the support radius; out: converged value
};

/// Where an evaluation writes its results (owned order). Optional fields may be nullptr.
struct HydroOutput {
  double *accel = nullptr; // dim*n
  double *dudt = nullptr;  // n
  double *rho = nullptr, *P = nullptr, *c = nullptr, *gradh = nullptr, *div_v = nullptr, *curl_v = nullptr,
         *v_signal = nullptr, *balsara = nullptr, *neighbours = nullptr;
};

/// Counters of the last evaluation (local unless stated).
struct HydroStats {
  double dt_cfl = 0;          // global minimum of 2 C H / v_sig
  double neighbours_mean = 0; // global mean number of neighbours inside H (self included)
  double neighbours_min = 0, neighbours_max = 0;
  double H_max = 0;           // global
  double r_cut = 0;           // halo depth used
  long long pairs = 0;        // force pairs evaluated (local)
  long long density_candidates = 0;
  int ghosts = 0, mirrors = 0;
  int halo_retries = 0;
  double bytes_halo = 0;
};

template <int D> class Hydro {
public:
  Hydro(const Config &cfg, const Box &box, Domain &domain);
  /// Evaluates accelerations and du/dt for the owned particles (collective).
  PetscErrorCode evaluate(const HydroState &in, HydroOutput &out);
  const HydroStats &stats() const { return stats_; }
  double r_cut() const { return r_cut_; }
  void set_r_cut(double r) { r_cut_ = r; }

private:
  struct Neighbour {
    double r, m;
    double dx[D], dv[D];
  };
  PetscErrorCode build_frame(const HydroState &in);
  PetscErrorCode exchange_derived();
  template <class K> PetscErrorCode density_pass(double *need);
  template <class K> void density_particle(int k, const int cell[3], double *need);
  template <class K> void force_pass();
  template <class K> void force_cell_pair(int a, int b);
  void wrap(double *x) const;

  const Config &cfg_;
  Box box_;
  Domain &dom_;
  Halo halo_;
  double r_cut_ = 0;
  HydroStats stats_;

  // Raw (unsorted) particle list of one evaluation: [owned | halo ghosts | mirror ghosts].
  int n_own_ = 0, n_raw_ = 0;
  std::vector<double> raw_x_, raw_v_, raw_m_, raw_u_, raw_H_, raw_alpha_;
  std::vector<int> mirror_source_; // raw index of each mirror ghost's source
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
  std::vector<Neighbour> buffer_;
};

} // namespace sph
