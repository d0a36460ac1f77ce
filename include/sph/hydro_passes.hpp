#pragma once
// The SPH passes over the shared frame (hydro_frame.hpp), one class each, defined in
// src/physics/hydro_impl.hpp: the density pass (the support radius by Newton's method, the density,
// the grad-h terms), the gradient pass (matrix-corrected velocity gradients and what the switches and
// conduction sum from them; the corrected-gradient moments), and the force pass (accelerations, du/dt,
// the time-step bounds). The kernel is a compile-time parameter of each.
#include "sph/hydro_frame.hpp"

namespace sph {

/// The pair-viscosity forms the force loop is compiled for, one instantiation each: none, Monaghan
/// (1997) with its signal velocity (METHODS §4.2), Monaghan-Gingold (§4.1), Monaghan-97 along the
/// compression axes (the compression switch's -av_directional), von Neumann-Richtmyer-Landshoff (a bulk
/// viscous pressure, -av_type vnr), and Monaghan-97 or Monaghan-Gingold on velocities reconstructed to
/// the pair midpoint (-av_reconstruct).
enum class PairViscosity { None, Monaghan97, MonaghanGingold, Directional, VNR, ReconstructedM97, ReconstructedMG };
/// The conduction forms of the force loop: none, Price (2008), SPHENIX (Borrow et al. 2022).
enum class PairConduction { None, Price08, Sphenix };

template <int D> class DensityPass {
public:
  DensityPass(const Config &cfg, HydroFrame<D> &f) : cfg_(cfg), f_(f) {}
  /// The support radius, density and grad-h factor of every frame particle; *need > 0 when a support
  /// outgrew the halo (the caller enlarges it and calls again).
  template <class K> PetscErrorCode density_pass(double *need);
  void equation_of_state();

private:
  /// One-sided Newton for particle k. Candidates come from the partner lists l1 (its own) and l2
  /// (transposed), complete within R_known, or, without lists or beyond R_known, from the cells.
  template <class K>
  void density_particle(int k, double *need, const int *l1 = nullptr, int n1 = 0, const int *l2 = nullptr,
                        int n2 = 0, double R_known = 0);
  template <class K, bool DI> void density_pairs(int i, const int *list, int n);
  template <class K> void finish_density(int k, double H, bool capped);
  void stored_density(int k);
  const Config &cfg_;
  HydroFrame<D> &f_;
};

template <int D> class GradientPass {
public:
  GradientPass(const Config &cfg, HydroFrame<D> &f) : cfg_(cfg), f_(f) {}
  template <class K> void gradient_pass();
  void finish_gradients(int k, HydroOutput &out, int owned_index);
  PetscErrorCode finish_correction();

private:
  using PairFrame = typename HydroFrame<D>::PairFrame;
  using PairKernel = typename HydroFrame<D>::PairKernel;
  template <class K, int MODE> void gradient_pairs(int i, const int *list, int n);
  template <class K> void moment_pairs(int i, const int *list, int n);
  const Config &cfg_;
  HydroFrame<D> &f_;
};

template <int D> class ForcePass {
public:
  ForcePass(const Config &cfg, HydroFrame<D> &f) : cfg_(cfg), f_(f) {}
  template <class K> void force_pass();
  /// -sph_regularise zero_mean: its pair force and work (sph/regularise.hpp), added to the force
  /// pass's accelerations and du/dt.
  void regularise_pass();

private:
  using PairFrame = typename HydroFrame<D>::PairFrame;
  using PairKernel = typename HydroFrame<D>::PairKernel;
  template <class K, PairViscosity AV, PairConduction AC, bool DI> void force_pairs(int i, const int *list, int n);
  template <class K, bool DI> void particle_work_pairs(int i, const int *list, int n);
  template <class K, bool DI> void ambient_pairs(int i, const int *list, int n);
  template <class K, bool DI, bool CENTRAL> void corrected_pairs(int i, const int *list, int n);
  const Config &cfg_;
  HydroFrame<D> &f_;
};

} // namespace sph
