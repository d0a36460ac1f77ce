#include "sph/snapshot.hpp"

#include <hdf5.h>
#include <mpi.h>
#include <petscsys.h>
#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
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

/// An attribute of n values: a scalar for n = 1 unless as_array (SWIFT's one-element arrays).
herr_t write_attr(hid_t loc, const char *name, hid_t type, hsize_t n, const void *data, bool as_array = false) {
  hid_t space = n == 1 && !as_array ? H5Screate(H5S_SCALAR) : H5Screate_simple(1, &n, nullptr);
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

/// SWIFT's periodicity flag, written into /RuntimePars beside the options (and not read back as one).
constexpr const char *kPeriodicKey = "PeriodicBoundariesOn";

/// A one-element array attribute (SWIFT writes its unit attributes so; readers take element 0).
herr_t write_array1_attr(hid_t loc, const char *name, double value) {
  return write_attr(loc, name, H5T_NATIVE_DOUBLE, 1, &value, true);
}

/// The physical dimension of each particle dataset, as powers of length, mass and time, and what it
/// holds: the SWIFT unit attributes of every dataset come from this one table.
struct DatasetUnits {
  const char *name;
  double L, M, t;
  const char *description;
};
const DatasetUnits kDatasetUnits[] = {
    {"Coordinates", 1, 0, 0, "Positions of the particles"},
    {"Velocities", 1, 0, -1, "Velocities of the particles (the fluid velocity u with the velocity separation)"},
    {"ParticleVelocities", 1, 0, -1, "Particle velocities V of the Imaeda-Inutsuka velocity separation"},
    {"Masses", 0, 1, 0, "Masses of the particles"},
    {"InternalEnergy", 2, 0, -2, "Specific internal energies u of the particles"},
    {"Density", -3, 1, 0, "SPH densities of the particles"},
    {"SmoothingLength", 1, 0, 0, "Smoothing lengths h = H / gamma_K (Dehnen & Aly 2012)"},
    {"KernelSupportRadius", 1, 0, 0, "Kernel support radii H of the particles"},
    {"Pressure", -1, 1, -2, "Pressures of the particles"},
    {"SoundSpeed", 1, 0, -1, "Sound speeds of the particles"},
    {"Accelerations", 1, 0, -2, "Accelerations of the particles (hydrodynamics and body forces)"},
    {"NumberOfNeighbours", 0, 0, 0, "Neighbours inside the support radius, self included"},
    {"ParticleIDs", 0, 0, 0, "Unique identifiers of the particles"},
    {"ViscosityParameters", 0, 0, 0, "Artificial viscosity coefficients alpha of the particles"},
    {"DiffusionParameters", 0, 0, 0, "Artificial conduction coefficients alpha_D of the particles"},
    {"EnergyDensity", -1, 1, -2, "DISPH energy densities q = sum_j m_j u_j W_ij"},
    {"CompressionIndicator", 0, 0, 0, "The compression switch's indicator xi of the particles"},
};

/// SWIFT's unit attributes on a particle dataset (exponents of U_I, U_L, U_M, U_T, U_t, the
/// expansion-factor and h exponents, the conversion factor to cgs and a description); a dataset the
/// table does not know gets none, which the snapshot_units test reports.
void write_dataset_units(hid_t dset, const char *name, const double units_cgs[3]) {
  for (const DatasetUnits &u : kDatasetUnits) {
    if (std::strcmp(u.name, name) != 0) continue;
    write_array1_attr(dset, "U_I exponent", 0.0);
    write_array1_attr(dset, "U_L exponent", u.L);
    write_array1_attr(dset, "U_M exponent", u.M);
    write_array1_attr(dset, "U_T exponent", 0.0);
    write_array1_attr(dset, "U_t exponent", u.t);
    write_array1_attr(dset, "a-scale exponent", 0.0);
    write_array1_attr(dset, "h-scale exponent", 0.0);
    const double cgs = std::pow(units_cgs[0], u.L) * std::pow(units_cgs[1], u.M) * std::pow(units_cgs[2], u.t);
    write_array1_attr(dset, "Conversion factor to CGS (not including cosmological corrections)", cgs);
    write_array1_attr(dset, "Conversion factor to physical CGS (including cosmological corrections)", cgs);
    write_string_attr(dset, "Description", u.description);
    return;
  }
}

} // namespace

namespace {

/// Silences HDF5's own error-stack printing while probing a file.
struct QuietH5 {
  H5E_auto2_t func;
  void *data;
  QuietH5() {
    H5Eget_auto2(H5E_DEFAULT, &func, &data);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietH5() { H5Eset_auto2(H5E_DEFAULT, func, data); }
};

} // namespace

SnapshotReader::~SnapshotReader() {
  if (file_ >= 0) H5Fclose(static_cast<hid_t>(file_));
}

bool SnapshotReader::open(const std::string &path, const std::string &option) {
  QuietH5 quiet;
  struct stat st;
  if (path.empty())
    problem_ = option + ": needs a file name";
  else if (stat(path.c_str(), &st) != 0)
    problem_ = option + " " + path + ": no such file";
  else if (H5Fis_hdf5(path.c_str()) <= 0)
    problem_ = option + " " + path + ": not an HDF5 file";
  else {
    file_ = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    if (file_ < 0) problem_ = option + " " + path + ": cannot open";
  }
  return problem_.empty();
}

bool SnapshotReader::exists(const std::string &object) const {
  QuietH5 quiet;
  if (file_ < 0) return false;
  // Every component of the path must exist for H5Lexists on the last one.
  size_t pos = 0;
  while ((pos = object.find('/', pos + 1)) != std::string::npos)
    if (H5Lexists(static_cast<hid_t>(file_), object.substr(0, pos).c_str(), H5P_DEFAULT) <= 0) return false;
  return H5Lexists(static_cast<hid_t>(file_), object.c_str(), H5P_DEFAULT) > 0;
}

bool SnapshotReader::has_attr(const std::string &group, const char *name) const {
  if (!exists(group)) return false;
  QuietH5 quiet;
  return H5Aexists_by_name(static_cast<hid_t>(file_), group.c_str(), name, H5P_DEFAULT) > 0;
}

double SnapshotReader::attr(const std::string &group, const char *name, double fallback) const {
  const std::vector<double> v = attrs(group, name);
  return v.empty() ? fallback : v[0];
}

namespace {

/// Every value of a numeric attribute, converted to T by HDF5 (empty if absent).
template <class T>
std::vector<T> read_attr(hid_t file, const std::string &group, const char *name, hid_t type) {
  hid_t a = H5Aopen_by_name(file, group.c_str(), name, H5P_DEFAULT, H5P_DEFAULT);
  hid_t sp = H5Aget_space(a);
  std::vector<T> v(static_cast<size_t>(std::max<hssize_t>(1, H5Sget_simple_extent_npoints(sp))));
  H5Aread(a, type, v.data());
  H5Sclose(sp);
  H5Aclose(a);
  return v;
}

} // namespace

std::vector<double> SnapshotReader::attrs(const std::string &group, const char *name) const {
  if (!has_attr(group, name)) return {};
  return read_attr<double>(static_cast<hid_t>(file_), group, name, H5T_NATIVE_DOUBLE);
}

std::vector<long long> SnapshotReader::int_attr(const std::string &group, const char *name) const {
  if (!has_attr(group, name)) return {};
  return read_attr<long long>(static_cast<hid_t>(file_), group, name, H5T_NATIVE_LLONG);
}

std::vector<std::pair<std::string, std::string>>
SnapshotReader::string_attrs(const std::string &group) const {
  std::vector<std::pair<std::string, std::string>> out;
  if (!exists(group)) return out;
  hid_t g = H5Gopen2(static_cast<hid_t>(file_), group.c_str(), H5P_DEFAULT);
  H5O_info_t info;
  H5Oget_info(g, &info);
  for (hsize_t k = 0; k < info.num_attrs; ++k) {
    hid_t a = H5Aopen_by_idx(g, ".", H5_INDEX_NAME, H5_ITER_INC, k, H5P_DEFAULT, H5P_DEFAULT);
    char name[512] = "";
    H5Aget_name(a, sizeof name, name);
    hid_t t = H5Aget_type(a);
    if (H5Tget_class(t) == H5T_STRING && !H5Tis_variable_str(t)) {
      std::string value(H5Tget_size(t), '\0');
      hid_t mt = H5Tcopy(t);
      H5Aread(a, mt, &value[0]);
      H5Tclose(mt);
      value.resize(std::strlen(value.c_str()));
      out.emplace_back(name, value);
    }
    H5Tclose(t);
    H5Aclose(a);
  }
  H5Gclose(g);
  return out;
}

long long SnapshotReader::rows(const std::string &dataset, int *cols) const {
  if (cols) *cols = 0;
  if (!exists(dataset)) return 0;
  hid_t ds = H5Dopen2(static_cast<hid_t>(file_), dataset.c_str(), H5P_DEFAULT);
  hid_t sp = H5Dget_space(ds);
  hsize_t dims[2] = {0, 1};
  const int rank = H5Sget_simple_extent_dims(sp, dims, nullptr);
  H5Sclose(sp);
  H5Dclose(ds);
  if (cols) *cols = rank == 2 ? static_cast<int>(dims[1]) : 1;
  return static_cast<long long>(dims[0]);
}

void SnapshotReader::read_rows(const std::string &dataset, long long start, long long count, int ncol_out,
                               std::vector<double> &out) const {
  hid_t ds = H5Dopen2(static_cast<hid_t>(file_), dataset.c_str(), H5P_DEFAULT);
  hid_t sp = H5Dget_space(ds);
  hsize_t dims[2] = {0, 1};
  const int rank = H5Sget_simple_extent_dims(sp, dims, nullptr);
  const hsize_t ncol = rank == 2 ? dims[1] : 1;
  hsize_t off[2] = {static_cast<hsize_t>(start), 0}, cnt[2] = {static_cast<hsize_t>(count), ncol};
  H5Sselect_hyperslab(sp, H5S_SELECT_SET, off, nullptr, cnt, nullptr);
  hid_t ms = H5Screate_simple(rank, cnt, nullptr);
  std::vector<double> buf(static_cast<size_t>(count) * ncol);
  if (count > 0) H5Dread(ds, H5T_NATIVE_DOUBLE, ms, sp, H5P_DEFAULT, buf.data());
  H5Sclose(ms);
  H5Sclose(sp);
  H5Dclose(ds);
  out.assign(static_cast<size_t>(count) * ncol_out, 0.0);
  for (long long i = 0; i < count; ++i)
    for (int c = 0; c < ncol_out && c < static_cast<int>(ncol); ++c)
      out[i * ncol_out + c] = buf[i * ncol + c];
}

void SnapshotReader::read_ints(const std::string &dataset, long long start, long long count,
                               std::vector<long long> &out) const {
  out.assign(static_cast<size_t>(count), 0);
  if (count <= 0) return;
  hid_t ds = H5Dopen2(static_cast<hid_t>(file_), dataset.c_str(), H5P_DEFAULT);
  hid_t sp = H5Dget_space(ds);
  hsize_t off = static_cast<hsize_t>(start), cnt = static_cast<hsize_t>(count);
  H5Sselect_hyperslab(sp, H5S_SELECT_SET, &off, nullptr, &cnt, nullptr);
  hid_t ms = H5Screate_simple(1, &cnt, nullptr);
  H5Dread(ds, H5T_NATIVE_LLONG, ms, sp, H5P_DEFAULT, out.data());
  H5Sclose(ms);
  H5Sclose(sp);
  H5Dclose(ds);
}

PetscErrorCode import_restart_options(MPI_Comm comm) {
  PetscFunctionBeginUser;
  char path[PETSC_MAX_PATH_LEN] = "";
  PetscBool set = PETSC_FALSE;
  PetscCall(PetscOptionsGetString(nullptr, nullptr, "-restart", path, sizeof path, &set));
  if (!set) PetscFunctionReturn(PETSC_SUCCESS);
  SnapshotReader r;
  PetscCheck(r.open(path, "-restart"), comm, PETSC_ERR_FILE_OPEN, "%s", r.problem().c_str());
  PetscCheck(r.has_attr("/RestartState", "Ranks") && r.exists("/RuntimePars") && r.exists("/PartType0"), comm,
             PETSC_ERR_FILE_UNEXPECTED,
             "-restart %s: not a restartable snapshot of this code (no /RestartState)", path);
  const int dim = static_cast<int>(r.attr("/Header", "Dimension", 0));
  PetscInt want = dim;
  PetscBool given = PETSC_FALSE;
  PetscCall(PetscOptionsGetInt(nullptr, nullptr, "-dim", &want, &given));
  PetscCheck(!given || want == dim, comm, PETSC_ERR_USER,
             "-restart %s: the snapshot holds a %d-D run, but -dim is %d", path, dim, static_cast<int>(want));
  for (const auto &kv : r.string_attrs("/RuntimePars")) {
    if (kv.first == "restart" || kv.first == "options_file" || kv.first == "options_left" ||
        kv.first == kPeriodicKey)
      continue;
    const std::string name = "-" + kv.first;
    PetscBool has;
    PetscCall(PetscOptionsHasName(nullptr, nullptr, name.c_str(), &has));
    if (!has)
      PetscCall(PetscOptionsSetValue(nullptr, name.c_str(), kv.second.empty() ? nullptr : kv.second.c_str()));
  }
  PetscBool has_dim;
  PetscCall(PetscOptionsHasName(nullptr, nullptr, "-dim", &has_dim));
  if (!has_dim) PetscCall(PetscOptionsSetValue(nullptr, "-dim", std::to_string(dim).c_str()));
  PetscFunctionReturn(PETSC_SUCCESS);
}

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

namespace {

/// The value of a setting in the header's parameters ("" if absent).
std::string setting(const SnapshotHeader &header, const char *key) {
  for (const auto &kv : header.parameters)
    if (kv.first == key) return kv.second;
  return "";
}

/// SWIFT's groups that readers expect beside the header: /Cosmology (not a cosmological run), /Policy,
/// /HydroScheme (the formulation, kernel, eta, viscosity, switch and conduction), /SubgridScheme (empty).
void write_swift_groups(hid_t file, const SnapshotHeader &header) {
  hid_t g = H5Gcreate2(file, "Cosmology", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  write_array1_attr(g, "Cosmological run", 0.0);
  H5Gclose(g);
  g = H5Gcreate2(file, "Policy", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  const int zero = 0, one = 1;
  write_attr(g, "cosmological integration", H5T_NATIVE_INT, 1, &zero);
  write_attr(g, "hydro", H5T_NATIVE_INT, 1, &one);
  write_attr(g, "external gravity", H5T_NATIVE_INT, 1, setting(header, "gravity") == "none" ? &zero : &one);
  H5Gclose(g);
  g = H5Gcreate2(file, "HydroScheme", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  write_string_attr(g, "Scheme", setting(header, "sph_formulation"));
  write_string_attr(g, "Kernel function", setting(header, "sph_kernel"));
  write_string_attr(g, "Kernel eta", setting(header, "sph_eta"));
  write_string_attr(g, "Viscosity Model", setting(header, "av_type"));
  write_string_attr(g, "Viscosity switch", setting(header, "av_switch"));
  write_string_attr(g, "Conduction Model", setting(header, "ac_type"));
  write_string_attr(g, "Adiabatic index", setting(header, "eos_gamma"));
  H5Gclose(g);
  g = H5Gcreate2(file, "SubgridScheme", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  H5Gclose(g);
}

/// /Header (GADGET/SWIFT attributes), /Code, /Units, /Parameters, /RuntimePars and /RestartState.
void write_header_groups(hid_t file, const SnapshotHeader &header, long long ntot, bool single) {
  hid_t g = H5Gcreate2(file, "Header", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  long long this_file[6] = {ntot, 0, 0, 0, 0, 0};
  unsigned int total[6] = {static_cast<unsigned int>(ntot & 0xffffffffu), 0, 0, 0, 0, 0};
  unsigned int high[6] = {static_cast<unsigned int>(ntot >> 32), 0, 0, 0, 0, 0};
  double mass_table[6] = {0, 0, 0, 0, 0, 0};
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
  write_string_attr(g, "Scene", header.scene);
  // The format's tag: readers (yt's SWIFT frontend) recognise the layout by it; /Code names the program.
  write_string_attr(g, "Code", "SWIFT");
  write_array1_attr(g, "Scale-factor", 1.0);
  H5Gclose(g);
  write_swift_groups(file, header);
  g = H5Gcreate2(file, "Code", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  write_string_attr(g, "Code", "sph");
  write_string_attr(g, "Version", kVersion);
  write_string_attr(g, "Git Revision", kGitHash);
  for (const auto &lv : library_versions()) write_string_attr(g, (lv.first + " version").c_str(), lv.second);
  H5Gclose(g);
  for (const char *group : {"Units", "InternalCodeUnits"}) { // one-element arrays, as SWIFT writes them
    g = H5Gcreate2(file, group, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    for (int k = 0; k < 3; ++k) write_array1_attr(g, kUnitKeys[k], header.units_cgs[k]);
    write_array1_attr(g, "Unit current in cgs (U_I)", 1.0);
    write_array1_attr(g, "Unit temperature in cgs (U_T)", 1.0);
    H5Gclose(g);
  }
  g = H5Gcreate2(file, "Parameters", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  for (const auto &kv : header.parameters) write_string_attr(g, kv.first.c_str(), kv.second);
  H5Gclose(g);
  g = H5Gcreate2(file, "RuntimePars", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  for (const auto &kv : header.runtime_pars) write_string_attr(g, kv.first.c_str(), kv.second);
  const int periodic = header.periodic ? 1 : 0; // SWIFT's key (not an option: the restart skips it)
  write_attr(g, kPeriodicKey, H5T_NATIVE_INT, 1, &periodic);
  H5Gclose(g);
  g = H5Gcreate2(file, "RestartState", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  write_attr(g, "Time", H5T_NATIVE_DOUBLE, 1, &header.time);
  write_attr(g, "TimeStep", H5T_NATIVE_DOUBLE, 1, &header.dt);
  write_attr(g, "Step", H5T_NATIVE_LLONG, 1, &header.step);
  for (const auto &kv : header.state) write_attr(g, kv.first.c_str(), H5T_NATIVE_DOUBLE, 1, &kv.second);
  for (const auto &kv : header.int_state)
    write_attr(g, kv.first.c_str(), H5T_NATIVE_LLONG, std::max<hsize_t>(1, kv.second.size()),
               kv.second.data());
  H5Gclose(g);
}

/// The XDMF sidecar of a snapshot: Polyvertex topology, 3-component geometry, one attribute per dataset.
PetscErrorCode write_xdmf(const std::string &path, double time, const std::vector<SnapshotField> &fields,
                          long long ntot, bool single) {
  PetscFunctionBeginUser;
  const std::string h5name = path.substr(path.find_last_of('/') + 1);
  const char *prec = single ? "4" : "8";
  std::ostringstream x;
  x.precision(17);
  x << "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n<Xdmf Version=\"2.0\">\n <Domain>\n"
    << "  <Grid Name=\"PartType0\" GridType=\"Uniform\">\n   <Time Value=\"" << time << "\"/>\n"
    << "   <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << ntot << "\"/>\n"
    << "   <Geometry GeometryType=\"XYZ\">\n    <DataItem Dimensions=\"" << ntot
    << " 3\" NumberType=\"Float\" Precision=\"" << prec << "\" Format=\"HDF\">" << h5name
    << ":/PartType0/Coordinates</DataItem>\n   </Geometry>\n";
  for (const SnapshotField &f : fields) {
    if (f.name == "Coordinates" || f.restart) continue;
    const bool vector = f.vector;
    x << "   <Attribute Name=\"" << f.name << "\" AttributeType=\"" << (vector ? "Vector" : "Scalar")
      << "\" Center=\"Node\">\n    <DataItem Dimensions=\"" << ntot << (vector ? " 3" : "")
      << "\" NumberType=\"Float\" Precision=\"" << prec << "\" Format=\"HDF\">" << h5name << ":/PartType0/"
      << f.name << "</DataItem>\n   </Attribute>\n";
  }
  x << "   <Attribute Name=\"ParticleIDs\" AttributeType=\"Scalar\" Center=\"Node\">\n    <DataItem "
       "Dimensions=\""
    << ntot << "\" NumberType=\"Int\" Precision=\"8\" Format=\"HDF\">" << h5name
    << ":/PartType0/ParticleIDs</DataItem>\n   </Attribute>\n  </Grid>\n </Domain>\n</Xdmf>\n";
  const std::string xmf = path.substr(0, path.size() - 3) + ".xmf";
  std::ofstream out(xmf + ".tmp");
  out << x.str();
  out.close();
  PetscCheck(out.good() && std::rename((xmf + ".tmp").c_str(), xmf.c_str()) == 0, PETSC_COMM_SELF,
             PETSC_ERR_FILE_WRITE, "cannot write %s", xmf.c_str());
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace

PetscErrorCode write_snapshot(MPI_Comm comm, const std::string &path, const SnapshotHeader &header,
                              int n_local, const std::vector<SnapshotField> &fields, const std::int64_t *ids,
                              const SnapshotFormat &format, double *bytes_written) {
  PetscFunctionBeginUser;
  const bool single = format.single;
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

  write_header_groups(file, header, ntot, single);

  hid_t part = H5Gcreate2(file, "PartType0", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  hid_t rpart = -1; // /RestartState/Particles, created with the first restart field
  hid_t dxpl = H5Pcreate(H5P_DATASET_XFER);
  H5Pset_dxpl_mpio(dxpl, H5FD_MPIO_COLLECTIVE);
  double bytes = 0;
  // Chunked datasets (optionally gzip-compressed; parallel HDF5 filters need collective writes).
  const hsize_t chunk_rows = static_cast<hsize_t>(std::max<long long>(1, std::min<long long>(ntot, 1 << 16)));
  auto create = [&](hid_t loc, const char *name, hid_t type, int rank, const hsize_t *dims) {
    hid_t fspace = H5Screate_simple(rank, dims, nullptr);
    hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    if (ntot > 0) {
      hsize_t chunk[2] = {chunk_rows, rank == 2 ? dims[1] : 1};
      H5Pset_chunk(dcpl, rank, chunk);
      if (format.compression > 0) {
        H5Pset_shuffle(dcpl);
        H5Pset_deflate(dcpl, static_cast<unsigned>(format.compression));
      }
    }
    hid_t dset = H5Dcreate2(loc, name, type, fspace, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    H5Pclose(dcpl);
    H5Sclose(fspace);
    return dset;
  };
  std::vector<double> buf;
  for (const SnapshotField &f : fields) {
    const bool vector = f.vector;
    const int nc = vector ? 3 : f.ncomp;
    const bool two_d = vector || nc > 1;
    if (f.restart && rpart < 0) {
      hid_t rs = H5Gopen2(file, "RestartState", H5P_DEFAULT);
      rpart = H5Gcreate2(rs, "Particles", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
      H5Gclose(rs);
    }
    const bool as_float = single && !f.restart;
    hsize_t gdims[2] = {static_cast<hsize_t>(ntot), static_cast<hsize_t>(nc)};
    hid_t dset = create(f.restart ? rpart : part, f.name.c_str(),
                        as_float ? H5T_NATIVE_FLOAT : H5T_NATIVE_DOUBLE, two_d ? 2 : 1, gdims);
    PetscCall(h5check(comm, dset, "create a dataset", f.name));
    hid_t fspace = H5Dget_space(dset);
    buf.assign(static_cast<size_t>(n_local) * nc, 0.0);
    for (int i = 0; i < n_local; ++i)
      for (int c = 0; c < f.ncomp; ++c)
        buf[static_cast<size_t>(nc) * i + c] = f.data[static_cast<size_t>(f.ncomp) * i + c];
    hsize_t start[2] = {static_cast<hsize_t>(offset), 0},
            count[2] = {static_cast<hsize_t>(n_local), static_cast<hsize_t>(nc)};
    H5Sselect_hyperslab(fspace, H5S_SELECT_SET, start, nullptr, count, nullptr);
    hid_t mspace = H5Screate_simple(two_d ? 2 : 1, count, nullptr);
    // Converted here: HDF5 breaks collective I/O for type conversions, and filters need it.
    herr_t st;
    if (as_float) {
      std::vector<float> fb(buf.begin(), buf.end());
      st = H5Dwrite(dset, H5T_NATIVE_FLOAT, mspace, fspace, dxpl, fb.data());
    } else {
      st = H5Dwrite(dset, H5T_NATIVE_DOUBLE, mspace, fspace, dxpl, buf.data());
    }
    PetscCall(h5check(comm, st, "write a dataset", f.name));
    if (!f.restart) write_dataset_units(dset, f.name.c_str(), header.units_cgs);
    bytes += static_cast<double>(ntot) * nc * (as_float ? 4 : 8);
    H5Sclose(mspace);
    H5Sclose(fspace);
    H5Dclose(dset);
  }
  if (rpart >= 0) H5Gclose(rpart);
  {
    hsize_t gdim = static_cast<hsize_t>(ntot);
    hid_t dset = create(part, "ParticleIDs", H5T_NATIVE_LLONG, 1, &gdim);
    PetscCall(h5check(comm, dset, "create a dataset", "ParticleIDs"));
    hid_t fspace = H5Dget_space(dset);
    hsize_t start = static_cast<hsize_t>(offset), count = static_cast<hsize_t>(n_local);
    H5Sselect_hyperslab(fspace, H5S_SELECT_SET, &start, nullptr, &count, nullptr);
    hid_t mspace = H5Screate_simple(1, &count, nullptr);
    std::vector<long long> idb(ids, ids + n_local);
    herr_t st = H5Dwrite(dset, H5T_NATIVE_LLONG, mspace, fspace, dxpl, idb.data());
    PetscCall(h5check(comm, st, "write a dataset", "ParticleIDs"));
    write_dataset_units(dset, "ParticleIDs", header.units_cgs);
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
    PetscCall(write_xdmf(path, header.time, fields, ntot, single));
  }
  PetscCallMPI(MPI_Barrier(comm));
  if (bytes_written) *bytes_written = bytes;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode write_series_xdmf(const std::string &dir, int count) {
  PetscFunctionBeginUser;
  std::ostringstream x;
  x << "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n<Xdmf Version=\"2.0\">\n <Domain>\n"
    << "  <Grid Name=\"run\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (int k = 0; k < count; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "snapshot_%04d", k);
    std::ifstream in(dir + "/" + name + ".xmf");
    if (!in) continue; // a snapshot removed by the user
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string text = ss.str();
    const size_t a = text.find("<Grid "), b = text.rfind("</Grid>");
    if (a == std::string::npos || b == std::string::npos) continue;
    std::string grid = text.substr(a, b + 7 - a);
    const std::string from = "Name=\"PartType0\"";
    const size_t p = grid.find(from);
    if (p != std::string::npos) grid.replace(p, from.size(), std::string("Name=\"") + name + "\"");
    x << "   " << grid << "\n";
  }
  x << "  </Grid>\n </Domain>\n</Xdmf>\n";
  const std::string path = dir + "/snapshots.xmf";
  std::ofstream out(path + ".tmp");
  out << x.str();
  out.close();
  PetscCheck(out.good() && std::rename((path + ".tmp").c_str(), path.c_str()) == 0, PETSC_COMM_SELF,
             PETSC_ERR_FILE_WRITE, "cannot write %s", path.c_str());
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace sph
