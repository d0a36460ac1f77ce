// Initial conditions from a file in the GADGET/SWIFT HDF5 layout (-scene file -ic path.h5): a
// SWIFT example's IC file, or one of our snapshots, runs unchanged on any number of ranks. Each rank
// reads a contiguous slice of /PartType0 and the particles then migrate to their owners.
#include <hdf5.h>
#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "sph/scene.hpp"

namespace sph {

namespace {

std::string ic_path() {
  char buf[PETSC_MAX_PATH_LEN] = "";
  PetscBool set = PETSC_FALSE;
  PetscOptionsGetString(nullptr, nullptr, "-ic", buf, sizeof buf, &set);
  return set ? std::string(buf) : std::string();
}

/// Silences HDF5's own error stack printing while probing a file.
struct QuietHDF5 {
  H5E_auto2_t func;
  void *data;
  QuietHDF5() {
    H5Eget_auto2(H5E_DEFAULT, &func, &data);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietHDF5() { H5Eset_auto2(H5E_DEFAULT, func, data); }
};

/// Header facts of an IC file (read identically on every rank).
struct ICHeader {
  bool ok = false;
  std::string problem; // empty when ok
  int dim = 3;
  double box[3] = {1, 1, 1};
  double origin[3] = {0, 0, 0}; // Header/BoxOrigin when present (our snapshots of boxes not at 0)
  long long n = 0;
  double mass_table = 0;
  bool has_h = false, has_ids = false, has_v = false, has_masses = false;
};

bool has_dataset(hid_t f, const char *name) { return H5Lexists(f, name, H5P_DEFAULT) > 0; }

ICHeader read_header(const std::string &path) {
  ICHeader h;
  QuietHDF5 quiet;
  struct stat st;
  if (path.empty()) {
    h.problem = "-scene file needs -ic path.h5";
    return h;
  }
  if (stat(path.c_str(), &st) != 0) {
    h.problem = "-ic " + path + ": no such file";
    return h;
  }
  if (H5Fis_hdf5(path.c_str()) <= 0) {
    h.problem = "-ic " + path + ": not an HDF5 file";
    return h;
  }
  hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) {
    h.problem = "-ic " + path + ": cannot open";
    return h;
  }
  if (!has_dataset(f, "/PartType0") || !has_dataset(f, "/PartType0/Coordinates")) {
    h.problem = "-ic " + path + ": missing dataset /PartType0/Coordinates";
  } else if (!has_dataset(f, "/PartType0/InternalEnergy")) {
    h.problem = "-ic " + path + ": missing dataset /PartType0/InternalEnergy";
  } else {
    hid_t ds = H5Dopen2(f, "/PartType0/Coordinates", H5P_DEFAULT);
    hid_t sp = H5Dget_space(ds);
    hsize_t dims[2] = {0, 0};
    const int rank = H5Sget_simple_extent_dims(sp, dims, nullptr);
    H5Sclose(sp);
    H5Dclose(ds);
    h.n = static_cast<long long>(dims[0]);
    const int ncol = rank == 2 ? static_cast<int>(dims[1]) : 1;
    h.dim = std::min(3, ncol);
    if (H5Lexists(f, "/Header", H5P_DEFAULT) > 0) {
      hid_t g = H5Gopen2(f, "/Header", H5P_DEFAULT);
      if (H5Aexists(g, "Dimension") > 0) {
        hid_t a = H5Aopen(g, "Dimension", H5P_DEFAULT);
        int d = 3;
        H5Aread(a, H5T_NATIVE_INT, &d);
        H5Aclose(a);
        h.dim = d;
      }
      if (H5Aexists(g, "BoxSize") > 0) {
        hid_t a = H5Aopen(g, "BoxSize", H5P_DEFAULT);
        hid_t as = H5Aget_space(a);
        const hssize_t nb = H5Sget_simple_extent_npoints(as);
        std::vector<double> b(static_cast<size_t>(std::max<hssize_t>(nb, 1)));
        H5Aread(a, H5T_NATIVE_DOUBLE, b.data());
        for (int k = 0; k < 3; ++k) h.box[k] = nb >= 3 ? b[k] : b[0];
        H5Sclose(as);
        H5Aclose(a);
      } else {
        h.problem = "-ic " + path + ": missing attribute /Header/BoxSize";
      }
      if (H5Aexists(g, "BoxOrigin") > 0) {
        hid_t a = H5Aopen(g, "BoxOrigin", H5P_DEFAULT);
        hid_t as = H5Aget_space(a);
        if (H5Sget_simple_extent_npoints(as) == 3) H5Aread(a, H5T_NATIVE_DOUBLE, h.origin);
        H5Sclose(as);
        H5Aclose(a);
      }
      if (H5Aexists(g, "MassTable") > 0) {
        hid_t a = H5Aopen(g, "MassTable", H5P_DEFAULT);
        double mt[6] = {0, 0, 0, 0, 0, 0};
        H5Aread(a, H5T_NATIVE_DOUBLE, mt);
        H5Aclose(a);
        h.mass_table = mt[0];
      }
      H5Gclose(g);
    } else {
      h.problem = "-ic " + path + ": missing group /Header";
    }
    h.has_masses = has_dataset(f, "/PartType0/Masses");
    h.has_h = has_dataset(f, "/PartType0/SmoothingLength");
    h.has_ids = has_dataset(f, "/PartType0/ParticleIDs");
    h.has_v = has_dataset(f, "/PartType0/Velocities");
    if (h.problem.empty() && !h.has_masses && !(h.mass_table > 0))
      h.problem = "-ic " + path + ": missing dataset /PartType0/Masses (and no MassTable)";
    if (h.problem.empty() && h.n == 0) h.problem = "-ic " + path + ": no particles in /PartType0";
  }
  H5Fclose(f);
  h.ok = h.problem.empty();
  return h;
}

/// Reads rows [start, start+count) of a 1-D or 2-D dataset as doubles (ncol columns out).
void read_rows(hid_t f, const char *name, hsize_t start, hsize_t count, int ncol_out, std::vector<double> &out) {
  hid_t ds = H5Dopen2(f, name, H5P_DEFAULT);
  hid_t sp = H5Dget_space(ds);
  hsize_t dims[2] = {0, 1};
  const int rank = H5Sget_simple_extent_dims(sp, dims, nullptr);
  const hsize_t ncol = rank == 2 ? dims[1] : 1;
  hsize_t off[2] = {start, 0}, cnt[2] = {count, ncol};
  H5Sselect_hyperslab(sp, H5S_SELECT_SET, off, nullptr, cnt, nullptr);
  hid_t ms = H5Screate_simple(rank, cnt, nullptr);
  std::vector<double> buf(static_cast<size_t>(count * ncol));
  if (count > 0) H5Dread(ds, H5T_NATIVE_DOUBLE, ms, sp, H5P_DEFAULT, buf.data());
  H5Sclose(ms);
  H5Sclose(sp);
  H5Dclose(ds);
  out.assign(static_cast<size_t>(count) * ncol_out, 0.0);
  for (hsize_t i = 0; i < count; ++i)
    for (int c = 0; c < ncol_out && c < static_cast<int>(ncol); ++c) out[i * ncol_out + c] = buf[i * ncol + c];
}

class FileScene : public Scene {
public:
  const char *name() const override { return "file"; }
  const char *description() const override { return "initial conditions from a GADGET/SWIFT HDF5 file (-ic)"; }
  bool distributed() const override { return true; }
  SceneDefaults defaults(const std::string &) const override {
    SceneDefaults d;
    const ICHeader h = read_header(ic_path());
    d.dim = h.ok ? h.dim : 3;
    d.resolution = 1; // not used: the file fixes the particles
    d.t_end = 1.0;
    return d;
  }
  PetscErrorCode check(MPI_Comm comm, const Config &cfg) const override {
    PetscFunctionBeginUser;
    const ICHeader h = read_header(ic_path());
    PetscCheck(h.ok, comm, PETSC_ERR_FILE_OPEN, "%s", h.problem.c_str());
    const Box b = box(cfg);
    for (int a = 0; a < cfg.dim; ++a)
      PetscCheck(b.length[a] > 0 && std::isfinite(b.length[a]), comm, PETSC_ERR_USER,
                 "-ic %s: the box size %g along axis %d is not positive (Header/BoxSize or -ic_box_size)",
                 ic_path().c_str(), b.length[a], a);
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  Box box(const Config &cfg) const override {
    Box b;
    const ICHeader h = read_header(ic_path());
    for (int a = 0; a < 3; ++a) b.length[a] = a < cfg.dim ? h.box[a] : 1.0, b.lo[a] = a < cfg.dim ? h.origin[a] : 0.0;
    // The header's box, unless overridden (-ic_box_size L or Lx,Ly,Lz; -ic_box_origin x,y,z).
    PetscReal size[3] = {0, 0, 0}, origin[3] = {0, 0, 0};
    PetscInt ns = 3, no = 3;
    PetscBool set_size = PETSC_FALSE, set_origin = PETSC_FALSE;
    PetscOptionsGetRealArray(nullptr, nullptr, "-ic_box_size", size, &ns, &set_size);
    PetscOptionsGetRealArray(nullptr, nullptr, "-ic_box_origin", origin, &no, &set_origin);
    for (int a = 0; a < cfg.dim; ++a) {
      if (set_size) b.length[a] = ns == 1 ? size[0] : size[std::min<PetscInt>(a, ns - 1)];
      if (set_origin) b.lo[a] = origin[std::min<PetscInt>(a, no - 1)];
    }
    char kind[32] = "periodic";
    PetscOptionsGetString(nullptr, nullptr, "-ic_boundary", kind, sizeof kind, nullptr);
    for (int a = 0; a < cfg.dim; ++a)
      b.boundary[a] = !std::strcmp(kind, "mirror") ? Box::Boundary::Mirror
                      : !std::strcmp(kind, "open") ? Box::Boundary::Open
                                                   : Box::Boundary::Periodic;
    return b;
  }
  void generate(const Config &cfg, const Box &box, const Emit &emit) const override {
    const std::string path = ic_path();
    const ICHeader h = read_header(path);
    int rank = 0, size = 1;
    MPI_Comm_rank(PETSC_COMM_WORLD, &rank);
    MPI_Comm_size(PETSC_COMM_WORLD, &size);
    const hsize_t start = static_cast<hsize_t>(h.n * rank / size);
    const hsize_t count = static_cast<hsize_t>(h.n * (rank + 1) / size) - start;
    hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    std::vector<double> x, v, m, u, hs;
    read_rows(f, "/PartType0/Coordinates", start, count, 3, x);
    if (h.has_v) read_rows(f, "/PartType0/Velocities", start, count, 3, v);
    else v.assign(3 * count, 0.0);
    if (h.has_masses) read_rows(f, "/PartType0/Masses", start, count, 1, m);
    else m.assign(count, h.mass_table);
    read_rows(f, "/PartType0/InternalEnergy", start, count, 1, u);
    if (h.has_h) read_rows(f, "/PartType0/SmoothingLength", start, count, 1, hs);
    std::vector<long long> ids(count);
    if (h.has_ids && count > 0) {
      hid_t ds = H5Dopen2(f, "/PartType0/ParticleIDs", H5P_DEFAULT);
      hid_t sp = H5Dget_space(ds);
      hsize_t off = start, cnt = count;
      H5Sselect_hyperslab(sp, H5S_SELECT_SET, &off, nullptr, &cnt, nullptr);
      hid_t ms = H5Screate_simple(1, &cnt, nullptr);
      H5Dread(ds, H5T_NATIVE_LLONG, ms, sp, H5P_DEFAULT, ids.data());
      H5Sclose(ms);
      H5Sclose(sp);
      H5Dclose(ds);
    } else {
      for (hsize_t i = 0; i < count; ++i) ids[i] = static_cast<long long>(start + i); // assigned ids
    }
    H5Fclose(f);
    // Missing smoothing lengths: a guess from the mean interparticle spacing (the density pass
    // converges them). SWIFT's SmoothingLength is h in the Dehnen-Aly convention, H = gamma_K h.
    double volume = 1;
    for (int a = 0; a < cfg.dim; ++a) volume *= box.length[a];
    const double H_mean = support_guess(cfg, std::pow(volume / static_cast<double>(h.n), 1.0 / cfg.dim));
    const double gk = kernel_info(cfg.kernel).gamma_K[cfg.dim - 1];
    for (hsize_t i = 0; i < count; ++i) {
      ParticleInit p;
      for (int a = 0; a < 3; ++a) {
        p.x[a] = a < cfg.dim ? x[3 * i + a] : 0.0;
        p.v[a] = a < cfg.dim ? v[3 * i + a] : 0.0;
      }
      p.m = m[i];
      p.u = u[i];
      p.H = h.has_h && hs[i] > 0 && std::isfinite(hs[i]) ? gk * hs[i] : (h.has_h ? hs[i] : H_mean);
      p.id = ids[i];
      emit(p);
    }
  }
};

} // namespace

std::unique_ptr<Scene> make_file_scene() { return std::unique_ptr<Scene>(new FileScene); }

} // namespace sph
