#pragma once
// Block time steps (TS kdk_block): which particles can be in a pair with an active particle, so that
// an evaluation of the active ones builds its frame from those alone. A pair interacts closer than
// max(H_i, H_j). On a grid over the box, each cell holding an active particle (of any rank) reaches as
// far as the largest support radius guessed for its active particles times a margin; a particle is
// kept if its cell lies within the reach of such a cell (an active particle's own support), or if its
// own support may reach the nearest such cell (a larger inactive support). Periodic axes wrap; a mirror
// image is never closer to a particle than its source is, so walls need nothing more.
#include <mpi.h>
#include <petscsys.h>

#include <vector>

#include "sph/config.hpp"

namespace sph {

class ActiveRegion {
public:
  /// The owned particles (x: dim per particle, wrapped or not; H: support radii, an inactive one's at
  /// most as it will be; active flags) that can pair with an active particle of any rank, into keep
  /// (their indices, ascending). margin: an active particle's reach over its guessed support (its
  /// support may grow that much in the density pass); limit: the halo depth, the most any support may
  /// be (and the reach of every active particle when margin <= 0). Collective.
  PetscErrorCode select(MPI_Comm comm, const Box &box, int dim, int n, const double *x, const double *H,
                        const char *active, double margin, double limit, std::vector<int> *keep);
  /// The reach of the cell of owned particle i in the last select: an active particle's converged
  /// support radius must not exceed it (else select again with every reach at the limit).
  double reach_of(int i) const { return reach_[cell_of_[i]]; }

private:
  int n_[3] = {1, 1, 1};
  double inv_[3] = {0, 0, 0};
  std::vector<int> cell_of_;      // each owned particle's cell
  std::vector<float> reach_;      // per cell: its active particles' reach (< 0: none), before dilation
  std::vector<float> cover_, tmp_; // per cell: the largest reach covering it
  std::vector<int> dist_, itmp_;  // per cell: Chebyshev distance in cells to the nearest active cell
};

} // namespace sph
