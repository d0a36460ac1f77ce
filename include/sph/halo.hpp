#pragma once
// Ghost-particle halo (DESIGN §5): owned particles within the halo depth of a subdomain face are
// packed per neighbour offset (periodic images carry shifted coordinates; images landing on this
// rank are copied directly) and exchanged with MPI_Neighbor_alltoallv over the domain's graph
// communicator. The send lists are kept so later exchanges in the same evaluation (derived fields
// after the density pass, or any later pass) re-send along the same pattern.
#include <mpi.h>

#include <array>
#include <vector>

#include "sph/common.hpp"
#include "sph/domain.hpp"

namespace sph {

class Halo {
public:
  /// Builds the send lists for n owned particles at positions x (interleaved, stride dim) for a
  /// ghost depth r_ext; exchanges the counts.
  PetscErrorCode plan(const Domain &dom, const double *x, int n, double r_ext);

  /// Exchanges stride doubles per ghost. pack(i, shift, out) writes the record of owned particle i
  /// into out; shift is the periodic coordinate offset (3 values) to add to its position.
  /// recv receives n_ghost() records: first the local images, then those of each partner.
  template <class Pack> PetscErrorCode exchange(int stride, Pack &&pack, std::vector<double> &recv) {
    PetscFunctionBeginUser;
    send_buf_.resize(static_cast<size_t>(stride) * send_index_.size());
    for (size_t k = 0; k < send_index_.size(); ++k)
      pack(send_index_[k], shifts_[send_shift_[k]].data(), &send_buf_[k * stride]);
    recv.resize(static_cast<size_t>(stride) * n_ghost_);
    std::copy(send_buf_.begin(), send_buf_.begin() + static_cast<long>(stride) * n_self_, recv.begin());
    if (graph_ != MPI_COMM_NULL && !scount_.empty()) {
      const size_t nn = scount_.size();
      sc_.resize(nn), sd_.resize(nn), rc_.resize(nn), rd_.resize(nn);
      for (size_t k = 0; k < nn; ++k) {
        sc_[k] = stride * scount_[k];
        sd_[k] = stride * sdispl_[k];
        rc_[k] = stride * rcount_[k];
        rd_[k] = stride * rdispl_[k];
      }
      PetscCallMPI(MPI_Neighbor_alltoallv(send_buf_.data() + static_cast<size_t>(stride) * n_self_, sc_.data(),
                                          sd_.data(), MPI_DOUBLE,
                                          recv.data() + static_cast<size_t>(stride) * n_self_, rc_.data(),
                                          rd_.data(), MPI_DOUBLE, graph_));
    }
    bytes_sent_ += 8.0 * stride * (send_index_.size() - n_self_);
    PetscFunctionReturn(PETSC_SUCCESS);
  }

  int n_ghost() const { return n_ghost_; }
  int n_self() const { return n_self_; }
  int n_sent() const { return static_cast<int>(send_index_.size()); }
  double bytes_sent() const { return bytes_sent_; }

private:
  std::vector<int> send_index_, send_shift_;
  std::vector<std::array<double, 3>> shifts_;
  std::vector<int> scount_, sdispl_, rcount_, rdispl_; // per partner, in records
  std::vector<int> sc_, sd_, rc_, rd_;
  std::vector<double> send_buf_;
  std::vector<std::vector<int>> by_dest_index_, by_dest_shift_;
  MPI_Comm graph_ = MPI_COMM_NULL;
  int n_self_ = 0, n_ghost_ = 0;
  double bytes_sent_ = 0;
};

} // namespace sph
