#include "sph/halo.hpp"

#include <algorithm>

namespace sph {

PetscErrorCode Halo::plan(const Domain &dom, const double *x, int n, double r_ext) {
  PetscFunctionBeginUser;
  const int D = dom.dim;
  graph_ = dom.graph;
  // One entry per neighbour offset o in {-1,0,1}^D \ {0}: its destination, shift and face tests.
  struct Offset {
    int dest_slot;
    int shift;
    int o[3];
  };
  std::vector<Offset> offsets;
  shifts_.clear();
  const int nn = static_cast<int>(dom.neighbours.size());
  auto slot_of = [&](int r) {
    if (r == dom.rank) return 0;
    return 1 + static_cast<int>(std::lower_bound(dom.neighbours.begin(), dom.neighbours.end(), r) -
                                dom.neighbours.begin());
  };
  const int span[3] = {1, D > 1 ? 1 : 0, D > 2 ? 1 : 0};
  for (int oz = -span[2]; oz <= span[2]; ++oz)
    for (int oy = -span[1]; oy <= span[1]; ++oy)
      for (int ox = -span[0]; ox <= span[0]; ++ox) {
        if (!ox && !oy && !oz) continue;
        Offset off{0, 0, {ox, oy, oz}};
        int c[3];
        std::array<double, 3> shift = {0, 0, 0};
        bool valid = true;
        for (int a = 0; a < 3; ++a) {
          c[a] = dom.coord[a] + off.o[a];
          if (c[a] < 0) {
            if (!dom.box.periodic(a)) valid = false;
            c[a] += dom.procs[a];
            shift[a] = dom.box.length[a];
          } else if (c[a] >= dom.procs[a]) {
            if (!dom.box.periodic(a)) valid = false;
            c[a] -= dom.procs[a];
            shift[a] = -dom.box.length[a];
          }
        }
        if (!valid) continue;
        off.dest_slot = slot_of(dom.rank_of(c));
        off.shift = static_cast<int>(shifts_.size());
        shifts_.push_back(shift);
        offsets.push_back(off);
      }

  std::vector<std::vector<int>> &idx = by_dest_index_, &shf = by_dest_shift_;
  idx.resize(nn + 1), shf.resize(nn + 1);
  for (int s = 0; s <= nn; ++s) idx[s].clear(), shf[s].clear();
  for (int i = 0; i < n; ++i) {
    const double *xi = x + static_cast<size_t>(D) * i;
    int side[3] = {0, 0, 0}; // -1: near the low face, +1: near the high face, 2: near both
    for (int a = 0; a < D; ++a) {
      const bool low = xi[a] < dom.lo[a] + r_ext, high = xi[a] >= dom.hi[a] - r_ext;
      side[a] = low && high ? 2 : low ? -1 : high ? 1 : 0;
    }
    if (!side[0] && !side[1] && !side[2]) continue;
    for (const Offset &off : offsets) {
      bool send = true;
      for (int a = 0; a < D && send; ++a)
        if (off.o[a] != 0 && !(side[a] == 2 || side[a] == off.o[a])) send = false;
      if (!send) continue;
      idx[off.dest_slot].push_back(i);
      shf[off.dest_slot].push_back(off.shift);
    }
  }
  send_index_.clear();
  send_shift_.clear();
  scount_.assign(nn, 0), sdispl_.assign(nn, 0), rcount_.assign(nn, 0), rdispl_.assign(nn, 0);
  for (int s = 0; s <= nn; ++s) {
    if (s > 0) {
      scount_[s - 1] = static_cast<int>(idx[s].size());
      sdispl_[s - 1] = static_cast<int>(send_index_.size()) - static_cast<int>(idx[0].size());
    }
    send_index_.insert(send_index_.end(), idx[s].begin(), idx[s].end());
    send_shift_.insert(send_shift_.end(), shf[s].begin(), shf[s].end());
  }
  n_self_ = static_cast<int>(idx[0].size());
  if (nn > 0) PetscCallMPI(MPI_Neighbor_alltoall(scount_.data(), 1, MPI_INT, rcount_.data(), 1, MPI_INT, graph_));
  int acc = 0;
  for (int k = 0; k < nn; ++k) {
    rdispl_[k] = acc;
    acc += rcount_[k];
  }
  n_ghost_ = n_self_ + acc;
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace sph
