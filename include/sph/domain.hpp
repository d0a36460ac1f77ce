#pragma once
// Domain decomposition on a DMDA (DESIGN §4): each DMDA point is one background cell; its ownership
// ranges are the subdomains and its process grid gives the halo partners. The process grid is
// chosen here (honouring -da_processors_x/y/z) so that an impossible request fails with one clear
// message before the DMDA exists.
#include <petscdmda.h>

#include <array>
#include <vector>

#include "sph/config.hpp"

namespace sph {

class Domain {
public:
  Domain() = default;
  Domain(const Domain &) = delete;
  Domain &operator=(const Domain &) = delete;
  ~Domain();

  /// Creates the DMDA with background cells of edge about cell_hint and a process grid on which
  /// every subdomain is at least halo_depth wide. weights (optional, per axis and per DMDA cell)
  /// give the work per cell slab used to place the ownership ranges.
  PetscErrorCode create(MPI_Comm comm, const Box &box, int dim, double cell_hint, double halo_depth,
                        const std::array<std::vector<double>, 3> *weights = nullptr);
  /// Recreates a stored decomposition exactly (restart on the same number of ranks).
  PetscErrorCode create_fixed(MPI_Comm comm, const Box &box, int dim, const int cells[3], const int procs[3],
                              const std::array<std::vector<PetscInt>, 3> &ownership);
  /// Whether a weighted decomposition with subdomains of at least halo_depth exists on this grid.
  bool can_balance(double halo_depth) const;
  /// Max over ranks of the local count divided by the mean (collective).
  static PetscErrorCode imbalance(MPI_Comm comm, long long n_local, double *ratio);
  PetscErrorCode destroy();

  /// Rank owning a position (which must lie inside the box after periodic wrapping).
  int owner(const double *x) const;
  int rank_of(const int c[3]) const { return c[0] + procs[0] * (c[1] + procs[1] * c[2]); }
  /// Narrowest subdomain width over all ranks and decomposed (or periodic) axes.
  double min_width() const;

  MPI_Comm comm = MPI_COMM_NULL;
  MPI_Comm graph = MPI_COMM_NULL;   // neighbourhood graph of the unique halo partners
  std::vector<int> neighbours;      // unique partner ranks (excluding self), graph order
  DM da = nullptr;
  Box box;
  int dim = 3;
  int rank = 0, size = 1;
  int procs[3] = {1, 1, 1};
  int coord[3] = {0, 0, 0};
  int cells[3] = {1, 1, 1};         // DMDA cells per axis
  std::vector<double> edges[3];     // subdomain boundaries per axis (procs+1 values)
  std::array<std::vector<PetscInt>, 3> ownership; // DMDA cells per rank per axis
  double lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1}; // this rank's subdomain

private:
  PetscErrorCode choose_process_grid(double halo_depth);
  PetscErrorCode reset(MPI_Comm comm, const Box &box, int dim); // destroy, then set comm, box, rank
  PetscErrorCode finish(); // edges, DMDA, process coordinates and graph from cells/procs/ownership
  PetscErrorCode build_graph();
};

} // namespace sph
