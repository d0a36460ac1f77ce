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
  bool restart = false; // restart data: /RestartState/Particles/<name>, always double, not in the XDMF
};

/// The /Units attributes of length, mass and time (SWIFT's names), as written and read back.
inline constexpr const char *kUnitKeys[3] = {"Unit length in cgs (U_L)", "Unit mass in cgs (U_M)",
                                             "Unit time in cgs (U_t)"};

struct SnapshotHeader {
  double time = 0, dt = 0;
  long long step = 0;
  int dim = 3;
  double box[3] = {1, 1, 1};
  double origin[3] = {0, 0, 0}; // lower box corner (Header/BoxOrigin; 0 for the usual [0, L) boxes)
  bool periodic = true;            // every axis periodic (SWIFT's RuntimePars/PeriodicBoundariesOn)
  double units_cgs[3] = {1, 1, 1}; // cm, g, s per code unit (/Units, the datasets' conversion factors)
  std::string scene;
  std::vector<std::pair<std::string, std::string>> parameters;  // effective settings, defaults included
  std::vector<std::pair<std::string, std::string>> runtime_pars; // the options database as given
  std::vector<std::pair<std::string, double>> state;            // restart scalars
  std::vector<std::pair<std::string, std::vector<long long>>> int_state; // restart integer arrays
};

struct SnapshotFormat {
  bool single = false; // float32 for the /PartType0 floating-point datasets
  int compression = 0; // gzip level 0-9 (datasets are chunked either way)
};

/// Writes path (and the .xmf sidecar next to it).
PetscErrorCode write_snapshot(MPI_Comm comm, const std::string &path, const SnapshotHeader &header, int n_local,
                              const std::vector<SnapshotField> &fields, const std::int64_t *ids,
                              const SnapshotFormat &format, double *bytes_written);

/// Rewrites dir/snapshots.xmf: a temporal collection of the first count snapshots' grids (read
/// from their .xmf sidecars), so ParaView opens the whole run as one time series.
PetscErrorCode write_series_xdmf(const std::string &dir, int count);

/// A snapshot opened read-only on one rank (serial HDF5; every rank may open its own).
class SnapshotReader {
public:
  SnapshotReader() = default;
  SnapshotReader(const SnapshotReader &) = delete;
  SnapshotReader &operator=(const SnapshotReader &) = delete;
  ~SnapshotReader();
  /// Opens path; on failure returns false with a one-line reason (prefixed by option) in problem().
  bool open(const std::string &path, const std::string &option);
  const std::string &problem() const { return problem_; }
  bool exists(const std::string &object) const;
  bool has_attr(const std::string &group, const char *name) const;
  double attr(const std::string &group, const char *name, double fallback) const;
  std::vector<double> attrs(const std::string &group, const char *name) const; // empty if absent
  std::vector<long long> int_attr(const std::string &group, const char *name) const;
  /// Every string attribute of group as (name, value).
  std::vector<std::pair<std::string, std::string>> string_attrs(const std::string &group) const;
  /// Rows and columns of a 1-D or 2-D dataset (0 rows if absent).
  long long rows(const std::string &dataset, int *cols = nullptr) const;
  /// Rows [start, start + count) as doubles with ncol_out columns (missing columns are zero).
  void read_rows(const std::string &dataset, long long start, long long count, int ncol_out,
                 std::vector<double> &out) const;
  void read_ints(const std::string &dataset, long long start, long long count, std::vector<long long> &out) const;

private:
  long long file_ = -1;
  std::string problem_;
};

/// -restart path: the run's options stored in the snapshot (/RuntimePars) enter the options
/// database where the command line does not set them; the dimension must agree (collective).
PetscErrorCode import_restart_options(MPI_Comm comm);

/// The options database as (name, value) pairs, identical on every rank.
std::vector<std::pair<std::string, std::string>> options_as_pairs();

} // namespace sph
