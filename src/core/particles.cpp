#include "sph/particles.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "sph/log.hpp"

namespace sph {

Particles::~Particles() { destroy(); }

PetscErrorCode Particles::destroy() {
  PetscFunctionBeginUser;
  if (dm) PetscCall(DMDestroy(&dm));
  dm = nullptr;
  PetscFunctionReturn(PETSC_SUCCESS);
}

bool Particles::has(const char *name) const {
  for (const auto &f : real_fields)
    if (f.first == name) return true;
  return false;
}

PetscErrorCode Particles::create(MPI_Comm comm, int d, const std::vector<std::pair<std::string, int>> &extra) {
  PetscFunctionBeginUser;
  dim = d;
  PetscCall(DMCreate(comm, &dm));
  PetscCall(DMSetType(dm, DMSWARM));
  PetscCall(DMSetDimension(dm, dim));
  PetscCall(DMSwarmSetType(dm, DMSWARM_BASIC));
  PetscCall(DMSwarmInitializeFieldRegister(dm));
  real_fields = {{field::coordinates, dim}, {field::velocity, dim}, {field::mass, 1}, {field::u, 1}};
  for (const char *f : {field::H, field::rho, field::pressure, field::sound_speed, field::gradh, field::div_v,
                        field::div_v_prev, field::curl_v})
    real_fields.push_back({f, 1});
  real_fields.push_back({field::accel, dim});
  for (const char *f : {field::du_dt, field::v_signal, field::balsara, field::neighbours, field::fixed})
    real_fields.push_back({f, 1});
  for (const auto &e : extra) real_fields.push_back(e);
  for (const auto &f : real_fields) PetscCall(DMSwarmRegisterPetscDatatypeField(dm, f.first.c_str(), f.second, PETSC_REAL));
  PetscCall(DMSwarmRegisterPetscDatatypeField(dm, field::id, 1, PETSC_INT64));
  PetscCall(DMSwarmFinalizeFieldRegister(dm));
  PetscCall(DMSwarmSetLocalSizes(dm, 0, 256));
  PetscFunctionReturn(PETSC_SUCCESS);
}

int Particles::local_size() const {
  PetscInt n = 0;
  DMSwarmGetLocalSize(dm, &n);
  return static_cast<int>(n);
}

PetscErrorCode Particles::global_size(PetscInt *n) const {
  PetscFunctionBeginUser;
  PetscCall(DMSwarmGetSize(dm, n));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode Particles::get(const char *name, double **data) const {
  PetscFunctionBeginUser;
  PetscCall(DMSwarmGetField(dm, name, nullptr, nullptr, reinterpret_cast<void **>(data)));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode Particles::restore(const char *name, double **data) const {
  PetscFunctionBeginUser;
  PetscCall(DMSwarmRestoreField(dm, name, nullptr, nullptr, reinterpret_cast<void **>(data)));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode Particles::get_ids(std::int64_t **ids) const {
  PetscFunctionBeginUser;
  PetscCall(DMSwarmGetField(dm, field::id, nullptr, nullptr, reinterpret_cast<void **>(ids)));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode Particles::restore_ids(std::int64_t **ids) const {
  PetscFunctionBeginUser;
  PetscCall(DMSwarmRestoreField(dm, field::id, nullptr, nullptr, reinterpret_cast<void **>(ids)));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode Particles::append(const std::vector<ParticleInit> &p) {
  PetscFunctionBeginUser;
  const int n0 = local_size();
  const int n = n0 + static_cast<int>(p.size());
  PetscCall(DMSwarmSetLocalSizes(dm, n, std::max(256, n / 10)));
  double *x, *v, *m, *u, *H, *fx;
  std::int64_t *id;
  PetscCall(get(field::fixed, &fx));
  PetscCall(get(field::coordinates, &x));
  PetscCall(get(field::velocity, &v));
  PetscCall(get(field::mass, &m));
  PetscCall(get(field::u, &u));
  PetscCall(get(field::H, &H));
  PetscCall(get_ids(&id));
  for (size_t k = 0; k < p.size(); ++k) {
    const size_t i = n0 + k;
    for (int a = 0; a < dim; ++a) x[dim * i + a] = p[k].x[a], v[dim * i + a] = p[k].v[a];
    m[i] = p[k].m;
    u[i] = p[k].u;
    H[i] = p[k].H;
    id[i] = p[k].id;
    fx[i] = p[k].fixed ? 1.0 : 0.0;
    if (p[k].fixed)
      for (int a = 0; a < dim; ++a) v[dim * i + a] = 0.0;
  }
  PetscCall(restore(field::fixed, &fx));
  PetscCall(restore_ids(&id));
  PetscCall(restore(field::H, &H));
  PetscCall(restore(field::u, &u));
  PetscCall(restore(field::mass, &m));
  PetscCall(restore(field::velocity, &v));
  PetscCall(restore(field::coordinates, &x));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode Particles::migrate(const Domain &dom) {
  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(log_events().migrate, 0, 0, 0, 0));
  const int n = local_size();
  double *x;
  PetscInt *rank;
  PetscCall(get(field::coordinates, &x));
  PetscCall(DMSwarmGetField(dm, DMSwarmField_rank, nullptr, nullptr, reinterpret_cast<void **>(&rank)));
  for (int i = 0; i < n; ++i) {
    double *xi = x + static_cast<size_t>(dim) * i;
    for (int a = 0; a < dim; ++a) {
      if (!dom.box.periodic(a)) continue;
      const double L = dom.box.length[a];
      double y = std::fmod(xi[a] - dom.box.lo[a], L);
      if (y < 0) y += L;
      if (y >= L) y = 0;
      xi[a] = dom.box.lo[a] + y;
    }
    rank[i] = dom.owner(xi);
  }
  PetscCall(DMSwarmRestoreField(dm, DMSwarmField_rank, nullptr, nullptr, reinterpret_cast<void **>(&rank)));
  PetscCall(restore(field::coordinates, &x));
  PetscCall(DMSwarmMigrate(dm, PETSC_TRUE));
  PetscCall(PetscLogEventEnd(log_events().migrate, 0, 0, 0, 0));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode Particles::sort_by_cell(const Domain &dom) {
  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(log_events().sort, 0, 0, 0, 0));
  const int n = local_size();
  double *x;
  PetscCall(get(field::coordinates, &x));
  std::vector<long> key(n);
  for (int i = 0; i < n; ++i) {
    long c = 0, mult = 1;
    for (int a = 0; a < dim; ++a) {
      const double e = dom.box.length[a] / dom.cells[a];
      long k = static_cast<long>(std::floor((x[dim * i + a] - dom.box.lo[a]) / e));
      k = std::min<long>(std::max<long>(k, 0), dom.cells[a] - 1);
      c += mult * k;
      mult *= dom.cells[a];
    }
    key[i] = c;
  }
  PetscCall(restore(field::coordinates, &x));
  std::vector<int> perm(n);
  for (int i = 0; i < n; ++i) perm[i] = i;
  std::stable_sort(perm.begin(), perm.end(), [&](int a, int b) { return key[a] < key[b]; });
  bool identity = true;
  for (int i = 0; i < n && identity; ++i) identity = perm[i] == i;
  if (!identity) {
    std::vector<char> tmp;
    auto permute = [&](void *data, size_t bytes) {
      tmp.resize(bytes * n);
      char *d = static_cast<char *>(data);
      for (int i = 0; i < n; ++i) std::memcpy(&tmp[bytes * i], d + bytes * perm[i], bytes);
      std::memcpy(d, tmp.data(), bytes * n);
    };
    for (const auto &f : real_fields) {
      double *p;
      PetscCall(get(f.first.c_str(), &p));
      permute(p, sizeof(double) * f.second);
      PetscCall(restore(f.first.c_str(), &p));
    }
    std::int64_t *id;
    PetscCall(get_ids(&id));
    permute(id, sizeof(std::int64_t));
    PetscCall(restore_ids(&id));
  }
  PetscCall(PetscLogEventEnd(log_events().sort, 0, 0, 0, 0));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace sph
