#pragma once
// Owned particles in a DMSwarm of type DMSWARM_BASIC (DESIGN §2). State fields (coordinates,
// velocity, mass, u, optional alpha), derived fields written by each evaluation, and bookkeeping
// (int64 id, DMSwarm_rank for migration).
#include <petscdmswarm.h>

#include <cstdint>
#include <string>
#include <vector>

#include "sph/common.hpp"
#include "sph/domain.hpp"
#include "sph/scene.hpp"

namespace sph {

/// Names of the registered fields (DESIGN §2).
namespace field {
inline constexpr const char *coordinates = "coordinates";
inline constexpr const char *velocity = "velocity";
inline constexpr const char *mass = "mass";
inline constexpr const char *u = "u";
inline constexpr const char *alpha = "alpha";
inline constexpr const char *H = "support_radius";
inline constexpr const char *rho = "rho";
inline constexpr const char *pressure = "pressure";
inline constexpr const char *sound_speed = "sound_speed";
inline constexpr const char *gradh = "gradh";
inline constexpr const char *div_v = "div_v";
inline constexpr const char *div_v_prev = "div_v_prev"; // div v of the evaluation before the last
inline constexpr const char *curl_v = "curl_v";
inline constexpr const char *accel = "accel"; // kdk's cached end-of-step acceleration (carried through rebuilds)
inline constexpr const char *du_dt = "du_dt";
inline constexpr const char *v_signal = "v_signal";
inline constexpr const char *balsara = "balsara";
inline constexpr const char *neighbours = "neighbours";
inline constexpr const char *id = "id";
inline constexpr const char *fixed = "fixed"; // 1 for boundary particles that never move
// module fields (registered only when a module needs them)
inline constexpr const char *alpha_dt = "alpha_dt";             // cached d alpha/dt (Morris-Monaghan)
inline constexpr const char *dt_block = "dt_block"; // -ts_type kdk_block: each particle's allowed next step
inline constexpr const char *alpha_diff = "alpha_diff";         // SPHENIX conduction alpha_D
inline constexpr const char *accel_prev = "accel_prev";         // Cullen-Dehnen: last total acceleration
inline constexpr const char *alpha_loc = "alpha_loc";           // Cullen-Dehnen local alpha
inline constexpr const char *vsig_cd = "vsig_cd";               // Cullen-Dehnen signal velocity
inline constexpr const char *div_v_step = "div_v_step";         // div v one step ago (SPHENIX)
inline constexpr const char *comp_indicator = "comp_indicator"; // compression switch indicator I
inline constexpr const char *comp_mach = "comp_mach";           // compression Mach number M
inline constexpr const char *comp_state = "comp_state";         // compression switch on (1) / off (0)
inline constexpr const char *comp_toff = "comp_toff";           // time the off condition has lasted
inline constexpr const char *laplace_u = "laplace_u";           // Laplacian of u (SPHENIX conduction)
inline constexpr const char *alpha_max_ngb = "alpha_max_ngb";   // largest neighbour alpha
inline constexpr const char *energy_density = "energy_density"; // q (DISPH)
// Imaeda-Inutsuka: the velocity field that is not the state's (filter form: the particle velocity
// V; mass-matrix form: the fluid velocity u = S V)
inline constexpr const char *ii_velocity = "ii_velocity";
} // namespace field

class Particles {
public:
  Particles() = default;
  Particles(const Particles &) = delete;
  Particles &operator=(const Particles &) = delete;
  ~Particles();

  /// Registers the common fields plus the extra real fields (name, block size) the active modules need.
  PetscErrorCode create(MPI_Comm comm, int dim, const std::vector<std::pair<std::string, int>> &extra);
  bool has(const char *name) const;
  PetscErrorCode destroy();
  int local_size() const;
  PetscErrorCode global_size(PetscInt *n) const;
  /// Appends particles (state and id; the support radius guess goes into the H field).
  PetscErrorCode append(const std::vector<ParticleInit> &p);

  /// Raw access to a real field (length n * block size); pair every get with a restore.
  PetscErrorCode get(const char *name, double **data) const;
  PetscErrorCode restore(const char *name, double **data) const;
  PetscErrorCode get_ids(std::int64_t **ids) const;
  PetscErrorCode restore_ids(std::int64_t **ids) const;

  /// Wraps periodic coordinates, sends every particle to its owner (DMSwarmMigrate, BASIC type).
  PetscErrorCode migrate(const Domain &dom);
  /// Physically reorders all fields by the DMDA cell of each particle (x fastest).
  PetscErrorCode sort_by_cell(const Domain &dom);

  DM dm = nullptr;
  int dim = 3;

  /// Real fields with their block sizes (state, derived), in registration order.
  std::vector<std::pair<std::string, int>> real_fields;
};

} // namespace sph
