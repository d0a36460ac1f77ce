#include "sph/snapshot.hpp"

#include <hdf5.h>
#include <mpi.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "sph/version.hpp"

namespace sph {

namespace {

PetscErrorCode h5check(MPI_Comm comm, herr_t status, const char *what, const std::string &path) {
  PetscFunctionBeginUser;
  PetscCheck(status >= 0, comm, PETSC_ERR_FILE_WRITE, "HDF5 failed to %s in %s", what, path.c_str());
  PetscFunctionReturn(PETSC_SUCCESS);
}

herr_t write_attr(hid_t loc, const char *name, hid_t type, hsize_t n, const void *data) {
  hid_t space = n == 1 ? H5Screate(H5S_SCALAR) : H5Screate_simple(1, &n, nullptr);
  hid_t attr = H5Acreate2(loc, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  herr_t st = attr >= 0 ? H5Awrite(attr, type, data) : -1;
  if (attr >= 0) H5Aclose(attr);
  H5Sclose(space);
  return st;
}

herr_t write_string_attr(hid_t loc, const char *name, const std::string &value) {
  hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, value.size() + 1);
  H5Tset_strpad(type, H5T_STR_NULLTERM);
  hid_t space = H5Screate(H5S_SCALAR);
  hid_t attr = H5Acreate2(loc, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  herr_t st = attr >= 0 ? H5Awrite(attr, type, value.c_str()) : -1;
  if (attr >= 0) H5Aclose(attr);
  H5Sclose(space);
  H5Tclose(type);
  return st;
}

} // namespace

std::vector<std::pair<std::string, std::string>> options_as_pairs() {
  std::vector<std::pair<std::string, std::string>> out;
  char *all = nullptr;
  if (PetscOptionsGetAll(nullptr, &all) || !all) return out;
  std::istringstream in(all);
  std::string tok, key;
  while (in >> tok) {
    if (tok.size() > 1 && tok[0] == '-' && !(tok[1] >= '0' && tok[1] <= '9') && tok[1] != '.') {
      if (!key.empty()) out.emplace_back(key, "");
      key = tok.substr(1);
    } else if (!key.empty()) {
      out.emplace_back(key, tok);
      key.clear();
    }
  }
  if (!key.empty()) out.emplace_back(key, "");
  PetscFree(all);
  return out;
}

PetscErrorCode write_snapshot(MPI_Comm comm, const std::string &path, const SnapshotHeader &header, int n_local,
                              const std::vector<SnapshotField> &fields, const std::int64_t *ids, bool single,
                              double *bytes_written) {
  PetscFunctionBeginUser;
  int rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  long long nloc = n_local, offset = 0, ntot = 0;
  PetscCallMPI(MPI_Exscan(&nloc, &offset, 1, MPI_LONG_LONG, MPI_SUM, comm));
  if (rank == 0) offset = 0;
  PetscCallMPI(MPI_Allreduce(&nloc, &ntot, 1, MPI_LONG_LONG, MPI_SUM, comm));
  const std::string tmp = path + ".tmp";

  hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_fapl_mpio(fapl, comm, MPI_INFO_NULL);
  hid_t file = H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
  H5Pclose(fapl);
  PetscCall(h5check(comm, file, "create the file", tmp));

  // /Header (GADGET/SWIFT attributes), /Code, /Units, /Parameters, /RestartState
  {
    hid_t g = H5Gcreate2(file, "Header", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    long long this_file[6] = {ntot, 0, 0, 0, 0, 0};
    unsigned int total[6] = {static_cast<unsigned int>(ntot & 0xffffffffu), 0, 0, 0, 0, 0};
    unsigned int high[6] = {static_cast<unsigned int>(ntot >> 32), 0, 0, 0, 0, 0};
    double mass_table[6] = {0, 0, 0, 0, 0, 0};
    int flags[6] = {0, 0, 0, 0, 0, 0};
    const int one = 1, zero = 0;
    const double zero_d = 0;
    write_attr(g, "Time", H5T_NATIVE_DOUBLE, 1, &header.time);
    write_attr(g, "Redshift", H5T_NATIVE_DOUBLE, 1, &zero_d);
    write_attr(g, "BoxSize", H5T_NATIVE_DOUBLE, 3, header.box);
    write_attr(g, "BoxOrigin", H5T_NATIVE_DOUBLE, 3, header.origin);
    write_attr(g, "Dimension", H5T_NATIVE_INT, 1, &header.dim);
    write_attr(g, "NumPart_ThisFile", H5T_NATIVE_LLONG, 6, this_file);
    write_attr(g, "NumPart_Total", H5T_NATIVE_UINT, 6, total);
    write_attr(g, "NumPart_Total_HighWord", H5T_NATIVE_UINT, 6, high);
    write_attr(g, "MassTable", H5T_NATIVE_DOUBLE, 6, mass_table);
    write_attr(g, "NumFilesPerSnapshot", H5T_NATIVE_INT, 1, &one);
    write_attr(g, "Flag_Entropy_ICs", H5T_NATIVE_INT, 1, &zero);
    write_attr(g, "Flag_Cooling", H5T_NATIVE_INT, 1, &zero);
    write_attr(g, "Flag_Sfr", H5T_NATIVE_INT, 1, &zero);
    write_attr(g, "Flag_Feedback", H5T_NATIVE_INT, 1, &zero);
    write_attr(g, "Flag_StellarAge", H5T_NATIVE_INT, 1, &zero);
    write_attr(g, "Flag_Metals", H5T_NATIVE_INT, 1, &zero);
    write_attr(g, "Flag_DoublePrecision", H5T_NATIVE_INT, 1, single ? &zero : &one);
    (void)flags;
    write_string_attr(g, "Scene", header.scene);
    H5Gclose(g);
    g = H5Gcreate2(file, "Code", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    write_string_attr(g, "Code", "sph");
    write_string_attr(g, "Version", kVersion);
    write_string_attr(g, "Git Revision", kGitHash);
    H5Gclose(g);
    g = H5Gcreate2(file, "Units", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    const double unit = 1.0;
    for (const char *u : {"Unit length in cgs (U_L)", "Unit mass in cgs (U_M)", "Unit time in cgs (U_t)",
                          "Unit current in cgs (U_I)", "Unit temperature in cgs (U_T)"})
      write_attr(g, u, H5T_NATIVE_DOUBLE, 1, &unit);
    H5Gclose(g);
    g = H5Gcreate2(file, "Parameters", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    for (const auto &kv : header.parameters) write_string_attr(g, kv.first.c_str(), kv.second);
    H5Gclose(g);
    g = H5Gcreate2(file, "RuntimePars", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    for (const auto &kv : header.runtime_pars) write_string_attr(g, kv.first.c_str(), kv.second);
    H5Gclose(g);
    g = H5Gcreate2(file, "RestartState", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    write_attr(g, "Time", H5T_NATIVE_DOUBLE, 1, &header.time);
    write_attr(g, "TimeStep", H5T_NATIVE_DOUBLE, 1, &header.dt);
    write_attr(g, "Step", H5T_NATIVE_LLONG, 1, &header.step);
    for (const auto &kv : header.state) write_attr(g, kv.first.c_str(), H5T_NATIVE_DOUBLE, 1, &kv.second);
    H5Gclose(g);
  }

  hid_t part = H5Gcreate2(file, "PartType0", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  hid_t dxpl = H5Pcreate(H5P_DATASET_XFER);
  H5Pset_dxpl_mpio(dxpl, H5FD_MPIO_COLLECTIVE);
  double bytes = 0;
  std::vector<double> buf;
  for (const SnapshotField &f : fields) {
    const bool vector = f.vector;
    const int nc = vector ? 3 : f.ncomp;
    hsize_t gdims[2] = {static_cast<hsize_t>(ntot), static_cast<hsize_t>(nc)};
    hid_t fspace = H5Screate_simple(vector ? 2 : 1, gdims, nullptr);
    hid_t ftype = single ? H5T_NATIVE_FLOAT : H5T_NATIVE_DOUBLE;
    hid_t dset = H5Dcreate2(part, f.name.c_str(), ftype, fspace, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    PetscCall(h5check(comm, dset, "create a dataset", f.name));
    buf.assign(static_cast<size_t>(n_local) * nc, 0.0);
    for (int i = 0; i < n_local; ++i)
      for (int c = 0; c < f.ncomp; ++c) buf[static_cast<size_t>(nc) * i + c] = f.data[static_cast<size_t>(f.ncomp) * i + c];
    hsize_t start[2] = {static_cast<hsize_t>(offset), 0}, count[2] = {static_cast<hsize_t>(n_local), static_cast<hsize_t>(nc)};
    H5Sselect_hyperslab(fspace, H5S_SELECT_SET, start, nullptr, count, nullptr);
    hid_t mspace = H5Screate_simple(vector ? 2 : 1, count, nullptr);
    herr_t st = H5Dwrite(dset, H5T_NATIVE_DOUBLE, mspace, fspace, dxpl, buf.data());
    PetscCall(h5check(comm, st, "write a dataset", f.name));
    bytes += static_cast<double>(ntot) * nc * (single ? 4 : 8);
    H5Sclose(mspace);
    H5Sclose(fspace);
    H5Dclose(dset);
  }
  {
    hsize_t gdim = static_cast<hsize_t>(ntot);
    hid_t fspace = H5Screate_simple(1, &gdim, nullptr);
    hid_t dset = H5Dcreate2(part, "ParticleIDs", H5T_NATIVE_LLONG, fspace, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    hsize_t start = static_cast<hsize_t>(offset), count = static_cast<hsize_t>(n_local);
    H5Sselect_hyperslab(fspace, H5S_SELECT_SET, &start, nullptr, &count, nullptr);
    hid_t mspace = H5Screate_simple(1, &count, nullptr);
    std::vector<long long> idb(ids, ids + n_local);
    herr_t st = H5Dwrite(dset, H5T_NATIVE_LLONG, mspace, fspace, dxpl, idb.data());
    PetscCall(h5check(comm, st, "write a dataset", "ParticleIDs"));
    bytes += 8.0 * ntot;
    H5Sclose(mspace);
    H5Sclose(fspace);
    H5Dclose(dset);
  }
  H5Pclose(dxpl);
  H5Gclose(part);
  PetscCall(h5check(comm, H5Fclose(file), "close the file", tmp));
  PetscCallMPI(MPI_Barrier(comm));

  if (rank == 0) {
    PetscCheck(std::rename(tmp.c_str(), path.c_str()) == 0, PETSC_COMM_SELF, PETSC_ERR_FILE_WRITE,
               "cannot rename %s to %s", tmp.c_str(), path.c_str());
    // XDMF sidecar: Polyvertex topology, 3-component geometry, one attribute per dataset.
    const std::string h5name = path.substr(path.find_last_of('/') + 1);
    const char *prec = single ? "4" : "8";
    std::ostringstream x;
    x << "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n<Xdmf Version=\"2.0\">\n <Domain>\n"
      << "  <Grid Name=\"PartType0\" GridType=\"Uniform\">\n   <Time Value=\"" << header.time << "\"/>\n"
      << "   <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << ntot << "\"/>\n"
      << "   <Geometry GeometryType=\"XYZ\">\n    <DataItem Dimensions=\"" << ntot
      << " 3\" NumberType=\"Float\" Precision=\"" << prec << "\" Format=\"HDF\">" << h5name
      << ":/PartType0/Coordinates</DataItem>\n   </Geometry>\n";
    for (const SnapshotField &f : fields) {
      if (f.name == "Coordinates") continue;
      const bool vector = f.vector;
      x << "   <Attribute Name=\"" << f.name << "\" AttributeType=\"" << (vector ? "Vector" : "Scalar")
        << "\" Center=\"Node\">\n    <DataItem Dimensions=\"" << ntot << (vector ? " 3" : "")
        << "\" NumberType=\"Float\" Precision=\"" << prec << "\" Format=\"HDF\">" << h5name << ":/PartType0/"
        << f.name << "</DataItem>\n   </Attribute>\n";
    }
    x << "   <Attribute Name=\"ParticleIDs\" AttributeType=\"Scalar\" Center=\"Node\">\n    <DataItem Dimensions=\""
      << ntot << "\" NumberType=\"Int\" Precision=\"8\" Format=\"HDF\">" << h5name
      << ":/PartType0/ParticleIDs</DataItem>\n   </Attribute>\n  </Grid>\n </Domain>\n</Xdmf>\n";
    const std::string xmf = path.substr(0, path.size() - 3) + ".xmf";
    std::ofstream out(xmf + ".tmp");
    out << x.str();
    out.close();
    PetscCheck(out.good() && std::rename((xmf + ".tmp").c_str(), xmf.c_str()) == 0, PETSC_COMM_SELF,
               PETSC_ERR_FILE_WRITE, "cannot write %s", xmf.c_str());
  }
  PetscCallMPI(MPI_Barrier(comm));
  if (bytes_written) *bytes_written = bytes;
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace sph
