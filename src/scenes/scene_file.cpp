// Initial conditions from a file in the GADGET/SWIFT HDF5 layout (-scene file -ic path.h5): a
// SWIFT example's IC file, or one of our snapshots, runs unchanged on any number of ranks. Each rank
// reads a contiguous slice of /PartType0 and the particles then migrate to their owners.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "sph/scene.hpp"
#include "sph/snapshot.hpp"

namespace sph {

namespace {

std::string ic_path() {
  char buf[PETSC_MAX_PATH_LEN] = "";
  PetscBool set = PETSC_FALSE;
  PetscOptionsGetString(nullptr, nullptr, "-ic", buf, sizeof buf, &set);
  return set ? std::string(buf) : std::string();
}

/// Header facts of an IC file (read identically on every rank).
struct ICHeader {
  bool ok = false;
  std::string problem; // empty when ok
  int dim = 3;
  double box[3] = {1, 1, 1};
  double origin[3] = {0, 0, 0}; // Header/BoxOrigin when present (our snapshots of boxes not at 0)
  long long n = 0;
  double mass_table = 0;
  double units_cgs[3] = {1, 1, 1}; // /Units (SWIFT's names) when present
  bool has_h = false, has_ids = false, has_v = false, has_masses = false;
};

ICHeader read_header(const std::string &path) {
  ICHeader h;
  if (path.empty()) {
    h.problem = "-scene file needs -ic path.h5";
    return h;
  }
  SnapshotReader r;
  if (!r.open(path, "-ic")) {
    h.problem = r.problem();
    return h;
  }
  if (!r.exists("/PartType0/Coordinates")) {
    h.problem = "-ic " + path + ": missing dataset /PartType0/Coordinates";
  } else if (!r.exists("/PartType0/InternalEnergy")) {
    h.problem = "-ic " + path + ": missing dataset /PartType0/InternalEnergy";
  } else {
    int ncol = 1;
    h.n = r.rows("/PartType0/Coordinates", &ncol);
    h.dim = std::min(3, ncol);
    if (r.exists("/Header")) {
      h.dim = static_cast<int>(r.attr("/Header", "Dimension", h.dim));
      const std::vector<double> b = r.attrs("/Header", "BoxSize");
      if (b.empty()) h.problem = "-ic " + path + ": missing attribute /Header/BoxSize";
      for (int k = 0; k < 3 && !b.empty(); ++k) h.box[k] = b.size() >= 3 ? b[k] : b[0];
      const std::vector<double> o = r.attrs("/Header", "BoxOrigin");
      if (o.size() == 3) std::copy(o.begin(), o.end(), h.origin);
      h.mass_table = r.attr("/Header", "MassTable", 0.0); // the first entry: gas
      for (int k = 0; k < 3; ++k) {
        const std::vector<double> u = r.attrs("/Units", kUnitKeys[k]);
        if (!u.empty()) h.units_cgs[k] = u[0];
        if (!(h.units_cgs[k] > 0) || !std::isfinite(h.units_cgs[k]))
          h.problem = "-ic " + path + ": /Units/" + kUnitKeys[k] + " is not a positive number";
      }
    } else {
      h.problem = "-ic " + path + ": missing group /Header";
    }
    h.has_masses = r.exists("/PartType0/Masses");
    h.has_h = r.exists("/PartType0/SmoothingLength");
    h.has_ids = r.exists("/PartType0/ParticleIDs");
    h.has_v = r.exists("/PartType0/Velocities");
    if (h.problem.empty() && !h.has_masses && !(h.mass_table > 0))
      h.problem = "-ic " + path + ": missing dataset /PartType0/Masses (and no MassTable)";
    if (h.problem.empty() && h.n == 0) h.problem = "-ic " + path + ": no particles in /PartType0";
    // Every dataset has one row per particle; vectors one column per axis (missing ones would read as 0).
    if (h.problem.empty() && ncol < h.dim)
      h.problem = "-ic " + path + ": /PartType0/Coordinates has " + std::to_string(ncol) + " columns for a " +
                  std::to_string(h.dim) + "-D run";
    for (const char *name : {"Velocities", "Masses", "InternalEnergy", "SmoothingLength", "ParticleIDs"}) {
      const std::string ds = std::string("/PartType0/") + name;
      if (!h.problem.empty() || !r.exists(ds)) continue;
      int nc = 1;
      const long long rows = r.rows(ds, &nc);
      const bool vector = !std::strcmp(name, "Velocities");
      if (rows != h.n)
        h.problem = "-ic " + path + ": " + ds + " has " + std::to_string(rows) +
                    " rows, /PartType0/Coordinates " + std::to_string(h.n);
      else if (vector ? nc < h.dim : nc != 1)
        h.problem = "-ic " + path + ": " + ds + " has " + std::to_string(nc) + " columns, " +
                    (vector ? "fewer than the dimension " + std::to_string(h.dim) : std::string("not 1"));
    }
  }
  h.ok = h.problem.empty();
  return h;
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
    if (h.ok)
      for (int k = 0; k < 3; ++k) d.units_cgs[k] = h.units_cgs[k];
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
    const long long start = h.n * rank / size;
    const long long count = h.n * (rank + 1) / size - start;
    SnapshotReader f;
    f.open(path, "-ic");
    std::vector<double> x, v, m, u, hs;
    f.read_rows("/PartType0/Coordinates", start, count, 3, x);
    if (h.has_v) f.read_rows("/PartType0/Velocities", start, count, 3, v);
    else v.assign(3 * count, 0.0);
    if (h.has_masses) f.read_rows("/PartType0/Masses", start, count, 1, m);
    else m.assign(count, h.mass_table);
    f.read_rows("/PartType0/InternalEnergy", start, count, 1, u);
    if (h.has_h) f.read_rows("/PartType0/SmoothingLength", start, count, 1, hs);
    std::vector<long long> ids(count);
    if (h.has_ids) f.read_ints("/PartType0/ParticleIDs", start, count, ids);
    else
      for (long long i = 0; i < count; ++i) ids[i] = start + i; // assigned ids
    // Missing smoothing lengths: a guess from the mean interparticle spacing (the density pass
    // converges them). SWIFT's SmoothingLength is h in the Dehnen-Aly convention, H = gamma_K h.
    double volume = 1;
    for (int a = 0; a < cfg.dim; ++a) volume *= box.length[a];
    const double H_mean = support_guess(cfg, std::pow(volume / static_cast<double>(h.n), 1.0 / cfg.dim));
    const double gk = kernel_info(cfg.kernel).gamma_K[cfg.dim - 1];
    for (long long i = 0; i < count; ++i) {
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
