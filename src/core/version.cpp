// Versions of the libraries the build links, for -version and for every run's provenance
// (summary.json "libraries", the snapshot header).
#include <hdf5.h>
#include <mpi.h>
#include <petscversion.h>
#include <sundials/sundials_config.h>

#include <string>
#include <utility>
#include <vector>

#include "sph/version.hpp"

namespace sph {

std::vector<std::pair<std::string, std::string>> library_versions() {
  std::vector<std::pair<std::string, std::string>> v;
  v.push_back({"petsc", std::to_string(PETSC_VERSION_MAJOR) + "." + std::to_string(PETSC_VERSION_MINOR) +
                            "." + std::to_string(PETSC_VERSION_SUBMINOR)});
  v.push_back({"sundials", SUNDIALS_VERSION});
  unsigned maj = 0, min = 0, rel = 0;
  H5get_libversion(&maj, &min, &rel);
  v.push_back({"hdf5", std::to_string(maj) + "." + std::to_string(min) + "." + std::to_string(rel)});
  char mpi[MPI_MAX_LIBRARY_VERSION_STRING];
  int len = 0;
  MPI_Get_library_version(mpi, &len);
  std::string s(mpi, static_cast<size_t>(len));
  const size_t cut = s.find_first_of(",\n"); // "Open MPI v4.1.4, package: ..." -> "Open MPI v4.1.4"
  v.push_back({"mpi", cut == std::string::npos ? s : s.substr(0, cut)});
  return v;
}

} // namespace sph
