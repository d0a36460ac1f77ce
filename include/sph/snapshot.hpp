#pragma once
// Snapshots in the GADGET/SWIFT HDF5 layout (DESIGN §9), written collectively: each rank writes a
// hyperslab at its MPI_Exscan offset (ranks without particles still take part), to a temporary
// name renamed into place once complete. An XDMF sidecar lets ParaView open the file directly.
#include <cstdint>
#include <string>
#include <vector>

#include "sph/common.hpp"

namespace sph {

struct SnapshotField {
  std::string name;    // dataset name under /PartType0
  int ncomp = 1;       // components per particle in data
  const double *data = nullptr; // local values, n * ncomp
  bool vector = false; // a spatial vector: written as [N, 3], zero-padded below 3-D
};

struct SnapshotHeader {
  double time = 0, dt = 0;
  long long step = 0;
  int dim = 3;
  double box[3] = {1, 1, 1};
  double origin[3] = {0, 0, 0}; // lower box corner (Header/BoxOrigin; 0 for the usual [0, L) boxes)
  std::string scene;
  std::vector<std::pair<std::string, std::string>> parameters;  // effective settings, defaults included
  std::vector<std::pair<std::string, std::string>> runtime_pars; // the options database as given
  std::vector<std::pair<std::string, double>> state;            // restart scalars
};

/// Writes path (and the .xmf sidecar next to it).
PetscErrorCode write_snapshot(MPI_Comm comm, const std::string &path, const SnapshotHeader &header, int n_local,
                              const std::vector<SnapshotField> &fields, const std::int64_t *ids, bool single,
                              double *bytes_written);

/// The options database as (name, value) pairs, identical on every rank.
std::vector<std::pair<std::string, std::string>> options_as_pairs();

} // namespace sph
