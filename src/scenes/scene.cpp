#include "sph/scene.hpp"

#include <cmath>

#include "sph/arrangement.hpp"
#include "sph/riemann.hpp"

namespace sph {

PetscErrorCode Scene::check(MPI_Comm, const Config &) const { return PETSC_SUCCESS; }

PetscErrorCode Scene::diagnostics(MPI_Comm, const Config &, const Box &, const ParticleView &, double,
                                  Json &) const {
  return PETSC_SUCCESS;
}

PetscErrorCode Scene::timeseries(MPI_Comm, const Config &, const Box &, const ParticleView &, double,
                                 SeriesRow &) const {
  return PETSC_SUCCESS;
}

double support_guess(const Config &cfg, double dx) {
  return kernel_info(cfg.kernel).gamma_K[cfg.dim - 1] * cfg.eta * dx;
}

PetscErrorCode global_sum(MPI_Comm comm, double *values, int n) {
  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, values, n, MPI_DOUBLE, MPI_SUM, comm));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode global_max(MPI_Comm comm, double *values, int n) {
  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, values, n, MPI_DOUBLE, MPI_MAX, comm));
  PetscFunctionReturn(PETSC_SUCCESS);
}

double mix_uniform(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * (1.0 / 9007199254740992.0);
}

double hash_uniform(std::uint64_t id, std::uint64_t stream) {
  return mix_uniform(id * 0x9E3779B97F4A7C15ull + stream * 0xD1B54A32D192ED03ull + 0x632BE59BD9B4E019ull);
}

std::vector<std::pair<std::string, double>> Scene::history() const {
  std::vector<std::pair<std::string, double>> h;
  for (const auto &f : history_fields()) h.push_back({f.first, *f.second});
  return h;
}

void Scene::restore_history(const std::function<double(const std::string &, double)> &get) const {
  for (const auto &f : history_fields()) *f.second = get(f.first, *f.second);
}

namespace {

// ---------------------------------------------------------------------------------------------
/// Periodic unit box on a lattice at rest: the "does nothing move" test and the benchmark load.
class UniformScene : public Scene {
public:
  const char *name() const override { return "uniform"; }
  bool arranges() const override { return true; }
  const char *description() const override {
    return "lattice at rest, rho = 1, P = 1; the last axis periodic, between mirror walls or fixed layers";
  }
  std::vector<std::string> variants() const override { return {"periodic", "mirror", "fixed"}; }
  std::vector<std::string> parameters() const override { return {"-scene_pressure"}; }
  bool boosts() const override { return true; }
  static double pressure(const Config &cfg) { return cfg.scene_pressure > 0 ? cfg.scene_pressure : 1.0; }
  SceneDefaults defaults(const std::string &) const override {
    SceneDefaults d;
    d.dim = 3;
    d.resolution = 32;
    d.t_end = 0.1;
    d.av_type = AVType::None;
    d.av_switch = AVSwitch::None;
    return d;
  }
  Box box(const Config &cfg) const override {
    Box b;
    const int last = cfg.dim - 1;
    if (cfg.scene_variant == "mirror") b.boundary[last] = Box::Boundary::Mirror;
    if (cfg.scene_variant == "fixed") b.boundary[last] = Box::Boundary::Open;
    return b;
  }
  void generate(const Config &cfg, const Box &box, const Emit &emit) const override {
    const int R = cfg.resolution;
    const int n[3] = {R, R, R};
    const double dx[3] = {1.0 / R, 1.0 / R, 1.0 / R};
    const double m = 1.0 / std::pow(static_cast<double>(R), cfg.dim);
    const double u = pressure(cfg) / ((cfg.gamma - 1.0) * 1.0);
    const double H = support_guess(cfg, dx[0]);
    // Fixed variant: two kernel supports of lattice rows at each end of the last axis never move.
    const int layers = cfg.scene_variant == "fixed" ? static_cast<int>(std::ceil(2.2 * H / dx[0])) : 0;
    const int last = cfg.dim - 1;
    for_sites(cfg, cfg.dim, n, box.lo, dx, [&](int i, int j, int k, const double *x) {
      ParticleInit p;
      for (int d = 0; d < 3; ++d) p.x[d] = x[d];
      p.m = m;
      p.u = u;
      p.H = H;
      p.id = i + static_cast<std::int64_t>(R) * (j + static_cast<std::int64_t>(R) * k);
      const int c = last == 0 ? i : last == 1 ? j : k;
      p.fixed = c < layers || c >= R - layers;
      emit(p);
    });
  }
  PetscErrorCode diagnostics(MPI_Comm comm, const Config &cfg, const Box &, const ParticleView &p, double,
                             Json &errors) const override {
    PetscFunctionBeginUser;
    // Speeds relative to the bulk flow; density spread over the particles (a moving lattice keeps
    // its density exactly); the lattice density bias of the kernel is reported separately.
    double local[4] = {0, 0, 1e300, -1e300}, global[4];
    const double c = std::sqrt(cfg.gamma * (cfg.gamma - 1.0) * (pressure(cfg) / (cfg.gamma - 1.0)));
    for (int i = 0; i < p.n; ++i) {
      double v2 = 0;
      for (int d = 0; d < p.dim; ++d) {
        const double dv = p.v[i * p.dim + d] - cfg.scene_velocity[d];
        v2 += dv * dv;
      }
      local[0] = std::max(local[0], std::sqrt(v2) / c);
      local[1] = std::max(local[1], std::fabs(p.rho[i] - 1.0));
      local[2] = std::min(local[2], p.rho[i]);
      local[3] = std::max(local[3], p.rho[i]);
    }
    local[2] = -local[2];
    PetscCallMPI(MPI_Allreduce(local, global, 4, MPI_DOUBLE, MPI_MAX, comm));
    errors.set("max_speed_over_c", global[0]);
    errors.set("max_density_error", global[1]);
    errors.set("density_nonuniformity", (global[3] + global[2]) / (-global[2]));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
};

// ---------------------------------------------------------------------------------------------
/// Linear sound wave (METHODS §6.11): rho = 1 + A sin(2 pi x), v = A c sin(2 pi x), c = 1.
class SoundScene : public Scene {
public:
  const char *name() const override { return "sound"; }
  bool arranges() const override { return true; }
  const char *description() const override { return "linear sound wave along x, A = 1e-4 (-scene_amplitude), c = 1"; }
  static double amp(const Config &cfg) { return cfg.scene_amplitude > 0 ? cfg.scene_amplitude : 1e-4; }
  PetscErrorCode check(MPI_Comm comm, const Config &cfg) const override {
    PetscFunctionBeginUser;
    PetscCheck(amp(cfg) < 1, comm, PETSC_ERR_USER,
               "-scene_amplitude %g: the density 1 + A sin(2 pi x) must stay positive (A < 1)", amp(cfg));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  SceneDefaults defaults(const std::string &) const override {
    SceneDefaults d;
    d.dim = 1;
    d.resolution = 64;
    d.t_end = 1.0;
    d.av_type = AVType::None;
    d.av_switch = AVSwitch::None;
    d.h_tolerance = 1e-10; // smoothing-length noise must stay far below the 1e-4 wave
    return d;
  }
  /// Transverse extent in 2-D/3-D: eight lattice spacings, so the slab holds the kernel support.
  static double transverse(const Config &cfg) { return 8.0 / cfg.resolution; }
  Box box(const Config &cfg) const override {
    Box b;
    b.length[1] = b.length[2] = transverse(cfg);
    return b;
  }
  void generate(const Config &cfg, const Box &box, const Emit &emit) const override {
    const int R = cfg.resolution;
    const int n[3] = {R, 8, 8};
    const double dx[3] = {1.0 / R, 1.0 / R, 1.0 / R};
    const double vol = cfg.dim == 1 ? 1.0 : cfg.dim == 2 ? transverse(cfg) : transverse(cfg) * transverse(cfg);
    const double N = R * std::pow(8.0, cfg.dim - 1);
    const double m = vol / N;
    const double P0 = 1.0 / cfg.gamma; // c = 1 at rho = 1
    const double A = amp(cfg);
    for_sites(cfg, cfg.dim, n, box.lo, dx, [&](int i, int j, int k, const double *xl) {
      // Equal masses: place x so that the cumulative mass matches the lattice point's,
      // x + A (1 - cos 2 pi x) / (2 pi) = s  (Newton).
      const double s = xl[0];
      double x = s;
      for (int it = 0; it < 50; ++it) {
        const double f = x + A * (1.0 - std::cos(2 * kPi * x)) / (2 * kPi) - s;
        const double df = 1.0 + A * std::sin(2 * kPi * x);
        const double dxn = f / df;
        x -= dxn;
        if (std::fabs(dxn) < 1e-16) break;
      }
      const double rho = 1.0 + A * std::sin(2 * kPi * x);
      const double P = P0 + (rho - 1.0); // adiabatic, c^2 = 1
      ParticleInit p;
      p.x[0] = x;
      p.x[1] = xl[1];
      p.x[2] = xl[2];
      p.v[0] = A * std::sin(2 * kPi * x);
      p.m = m;
      p.u = P / ((cfg.gamma - 1.0) * rho);
      p.H = support_guess(cfg, dx[0]);
      p.id = i + static_cast<std::int64_t>(R) * (j + 8 * static_cast<std::int64_t>(k));
      emit(p);
    });
  }
  PetscErrorCode diagnostics(MPI_Comm comm, const Config &cfg, const Box &, const ParticleView &p, double t,
                             Json &errors) const override {
    PetscFunctionBeginUser;
    // The lattice sum of a kernel carries a constant relative density bias that depends on eta
    // only (large for Wendland kernels, Dehnen & Aly 2012). It scales the whole field and does not
    // propagate, so the wave error is also reported for rho / <rho>, which removes it.
    double sums[2] = {0, 0}, gsums[2];
    for (int i = 0; i < p.n; ++i) sums[0] += p.rho[i], sums[1] += 1.0;
    PetscCallMPI(MPI_Allreduce(sums, gsums, 2, MPI_DOUBLE, MPI_SUM, comm));
    const double mean = gsums[0] / gsums[1];
    double local[3] = {0, 0, 0}, global[3];
    for (int i = 0; i < p.n; ++i) {
      const double x = p.x[i * p.dim];
      const double phase = std::sin(2 * kPi * (x - t));
      local[0] += std::fabs(p.rho[i] - (1.0 + amp(cfg) * phase));
      local[1] += std::fabs(p.v[i * p.dim] - amp(cfg) * phase);
      local[2] += std::fabs(p.rho[i] / mean - 1.0 - amp(cfg) * phase);
    }
    PetscCallMPI(MPI_Allreduce(local, global, 3, MPI_DOUBLE, MPI_SUM, comm));
    const double n = gsums[1];
    errors.set("L1_density", global[0] / n);
    errors.set("L1_velocity", global[1] / n);
    errors.set("L1_density_perturbation", global[2] / n);
    errors.set("density_bias", mean - 1.0);
    PetscFunctionReturn(PETSC_SUCCESS);
  }
};

// ---------------------------------------------------------------------------------------------
/// Sod shock tube as a periodic slab (the SWIFT 3-D setup): box [0,2] x [0,0.5]^(d-1), interfaces at
/// x = 1 and x = 0 = 2; left rho = 1, P = 1 on spacing 1/R; right rho = 0.125, P = 0.1 on 2/R.
/// -scene_left / -scene_right set any two states (rho, P, vx: strong shocks, colliding flows); the
/// variant "spacing" (default) gives both equal masses, the right spacing (rho_L/rho_R)^(1/d) times the
/// left, and "mass" puts both on the left's lattice with masses in the density ratio.
class SodScene : public Scene {
public:
  const char *name() const override { return "sod"; }
  bool arranges() const override { return true; }
  const char *description() const override {
    return "Sod shock tube, periodic slab [0,2]x[0,0.5]^(d-1), equal-mass lattices";
  }
  std::vector<std::string> variants() const override { return {"spacing", "mass"}; }
  std::vector<std::string> parameters() const override { return {"-scene_left", "-scene_right"}; }
  SceneDefaults defaults(const std::string &) const override {
    SceneDefaults d;
    d.dim = 3;
    d.resolution = 64;
    d.t_end = 0.2;
    d.output_interval = 0.0;
    return d;
  }
  PetscErrorCode check(MPI_Comm comm, const Config &cfg) const override {
    PetscFunctionBeginUser;
    const int need = cfg.dim == 1 ? 8 : cfg.dim == 2 ? 2 : 4;
    PetscCheck(cfg.resolution % need == 0, comm, PETSC_ERR_USER,
               "-scene_resolution %d: the %dD sod slab needs a multiple of %d", cfg.resolution, cfg.dim, need);
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  Box box(const Config &) const override {
    Box b;
    b.length[0] = 2.0;
    b.length[1] = b.length[2] = 0.5;
    return b;
  }
  static PrimitiveState left(const Config &cfg) { return {cfg.scene_left[0], cfg.scene_left[2], cfg.scene_left[1]}; }
  static PrimitiveState right(const Config &cfg) {
    return {cfg.scene_right[0], cfg.scene_right[2], cfg.scene_right[1]};
  }
  /// Lattice counts per axis: left region [0,1] x [0,0.5]^(d-1) at spacing 1/R; the right region's
  /// spacing (rho_L/rho_R)^(1/d)/R (2/R in 3-D for Sod), so equal masses give the density ratio, or
  /// with variant "mass" the left's.
  static void counts(const Config &cfg, int nl[3], int nr[3]) {
    const int R = cfg.resolution;
    const double ratio =
        cfg.scene_variant == "mass" ? 1.0 : std::pow(cfg.scene_left[0] / cfg.scene_right[0], 1.0 / cfg.dim);
    nl[0] = R, nl[1] = nl[2] = R / 2;
    nr[0] = std::max(1, static_cast<int>(std::lround(R / ratio)));
    nr[1] = nr[2] = std::max(1, static_cast<int>(std::lround(0.5 * R / ratio)));
  }
  void generate(const Config &cfg, const Box &, const Emit &emit) const override {
    const double g = cfg.gamma;
    int nl[3], nr[3];
    counts(cfg, nl, nr);
    const double dl[3] = {1.0 / nl[0], 0.5 / nl[1], 0.5 / nl[2]};
    const double dr[3] = {1.0 / nr[0], 0.5 / nr[1], 0.5 / nr[2]};
    double NL = 1, NR = 1;
    for (int d = 0; d < cfg.dim; ++d) NL *= nl[d], NR *= nr[d];
    const double vol = std::pow(0.5, cfg.dim - 1);
    const PrimitiveState L = left(cfg), Rt = right(cfg);
    // Masses are equal when the counts are exact (always in 1-D and 3-D for Sod); each side keeps its density.
    const double mL = L.rho * vol / NL, mR = Rt.rho * vol / NR;
    const double lo_l[3] = {0, 0, 0}, lo_r[3] = {1, 0, 0};
    std::int64_t id = 0;
    auto side = [&](const int *n, const double *lo, const double *dx, double m, const PrimitiveState &st) {
      for_sites(cfg, cfg.dim, n, lo, dx, [&](int, int, int, const double *x) {
        ParticleInit p;
        for (int d = 0; d < 3; ++d) p.x[d] = x[d];
        p.v[0] = st.v;
        p.m = m;
        p.u = st.P / ((g - 1.0) * st.rho);
        p.H = support_guess(cfg, dx[0]);
        p.id = id++;
        emit(p);
      });
    };
    side(nl, lo_l, dl, mL, L);
    side(nr, lo_r, dr, mR, Rt);
  }
  /// The right-moving shock's position: the largest x in (1, 1.5) where the density exceeds the mean
  /// of the exact post-shock and right densities (-1 if that wave is a rarefaction, or past x = 1.5).
  static PetscErrorCode shock_position(MPI_Comm comm, const Config &cfg, const ParticleView &p, double t,
                                       double *measured, double *exact) {
    PetscFunctionBeginUser;
    const ExactRiemann ex(left(cfg), right(cfg), cfg.gamma);
    *measured = *exact = -1;
    const double xs = 1.0 + ex.right_wave_speed() * t;
    if (!(t > 0) || ex.p_star() <= right(cfg).P || !(xs < 1.5)) PetscFunctionReturn(PETSC_SUCCESS);
    const double mid = 0.5 * (ex.rho_star_right() + right(cfg).rho);
    double x_max = -1;
    for (int i = 0; i < p.n; ++i) {
      const double x = p.x[i * p.dim];
      if (x > 1.0 && x < 1.5 && p.rho[i] > mid) x_max = std::max(x_max, x);
    }
    PetscCall(global_max(comm, &x_max, 1));
    *measured = x_max, *exact = xs;
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscErrorCode diagnostics(MPI_Comm comm, const Config &cfg, const Box &, const ParticleView &p, double t,
                             Json &errors) const override {
    PetscFunctionBeginUser;
    const ExactRiemann exact(left(cfg), right(cfg), cfg.gamma);
    double local[4] = {0, 0, 0, 0}, global[4];
    for (int i = 0; i < p.n; ++i) {
      const double x = p.x[i * p.dim];
      if (!(x > 0.5 && x < 1.5)) continue;
      const PrimitiveState s = t > 0 ? exact.sample((x - 1.0) / t) : (x < 1.0 ? left(cfg) : right(cfg));
      local[0] += std::fabs(p.rho[i] - s.rho);
      local[1] += std::fabs(p.v[i * p.dim] - s.v);
      local[2] += std::fabs(p.P[i] - s.P);
      local[3] += 1.0;
    }
    PetscCallMPI(MPI_Allreduce(local, global, 4, MPI_DOUBLE, MPI_SUM, comm));
    const double n = global[3] > 0 ? global[3] : 1.0;
    errors.set("L1_density", global[0] / n);
    errors.set("L1_velocity", global[1] / n);
    errors.set("L1_pressure", global[2] / n);
    errors.set("window", "0.5 < x < 1.5");
    double xs = -1, xe = -1;
    PetscCall(shock_position(comm, cfg, p, t, &xs, &xe));
    if (xe > 0) {
      errors.set("shock_position", xs);
      errors.set("shock_position_exact", xe);
      errors.set("shock_travel_rel_error", std::fabs(xs - xe) / (xe - 1.0));
    }
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  /// Largest viscosity alpha near the exact shock front (x_s - 0.08 < x < x_s + 0.02).
  PetscErrorCode timeseries(MPI_Comm comm, const Config &cfg, const Box &, const ParticleView &p, double t,
                            SeriesRow &row) const override {
    PetscFunctionBeginUser;
    if (!p.alpha) PetscFunctionReturn(PETSC_SUCCESS);
    const ExactRiemann exact(left(cfg), right(cfg), cfg.gamma);
    const double xs = 1.0 + exact.right_wave_speed() * t;
    double amax = 0;
    for (int i = 0; i < p.n; ++i) {
      const double x = p.x[i * p.dim];
      if (x > xs - 0.08 && x < xs + 0.02) amax = std::max(amax, p.alpha[i]);
    }
    PetscCall(global_max(comm, &amax, 1));
    row.push_back({"alpha_at_shock", amax});
    PetscFunctionReturn(PETSC_SUCCESS);
  }
};

// ---------------------------------------------------------------------------------------------
/// Periodic unit box of randomly placed particles with random velocities (Mach about 1): the
/// rank-count-independence and stress test of the parallel machinery (nothing smooth about it).
class RandomScene : public Scene {
public:
  const char *name() const override { return "random"; }
  const char *description() const override {
    return "periodic box, random positions and velocities (Mach ~1), rho ~ 1, P = 1";
  }
  SceneDefaults defaults(const std::string &) const override {
    SceneDefaults d;
    d.dim = 3;
    d.resolution = 24;
    d.t_end = 1.0;
    return d;
  }
  Box box(const Config &) const override { return Box{}; }
  void generate(const Config &cfg, const Box &, const Emit &emit) const override {
    const long N = static_cast<long>(std::pow(static_cast<double>(cfg.resolution), cfg.dim));
    const double c = std::sqrt(cfg.gamma * (cfg.gamma - 1.0) * (1.0 / (cfg.gamma - 1.0)));
    for (long id = 0; id < N; ++id) {
      ParticleInit p;
      for (int a = 0; a < cfg.dim; ++a) {
        p.x[a] = hash_uniform(id, 1 + a);
        p.v[a] = 2.0 * c / std::sqrt(static_cast<double>(cfg.dim)) * (hash_uniform(id, 4 + a) - 0.5) * std::sqrt(3.0);
      }
      p.m = 1.0 / N;
      p.u = 1.0 / (cfg.gamma - 1.0);
      p.H = support_guess(cfg, 1.0 / cfg.resolution);
      p.id = id;
      emit(p);
    }
  }
};

struct SceneEntry {
  const char *name;
  std::unique_ptr<Scene> (*make)();
};

const std::vector<SceneEntry> &registry() {
  static const std::vector<SceneEntry> r = {
      {"uniform", [] { return std::unique_ptr<Scene>(new UniformScene); }},
      {"sound", [] { return std::unique_ptr<Scene>(new SoundScene); }},
      {"sod", [] { return std::unique_ptr<Scene>(new SodScene); }},
      {"random", [] { return std::unique_ptr<Scene>(new RandomScene); }},
      {"square", [] { return make_square_scene(); }},
      {"kh", [] { return make_kh_scene(); }},
      {"gresho", [] { return make_gresho_scene(); }},
      {"sedov", [] { return make_sedov_scene(); }},
      {"noh", [] { return make_noh_scene(); }},
      {"shear", [] { return make_shear_scene(); }},
      {"blob", [] { return make_blob_scene(); }},
      {"contact", [] { return make_contact_scene(); }},
      {"ring", [] { return make_ring_scene(); }},
      {"rt", [] { return make_rt_scene(); }},
      {"atmosphere", [] { return make_atmosphere_scene(); }},
      {"file", [] { return make_file_scene(); }},
  };
  return r;
}

} // namespace

std::unique_ptr<Scene> make_scene(const std::string &name) {
  for (const auto &e : registry())
    if (name == e.name) return e.make();
  return nullptr;
}

std::vector<std::string> scene_names() {
  std::vector<std::string> names;
  for (const auto &e : registry()) names.emplace_back(e.name);
  return names;
}

} // namespace sph
