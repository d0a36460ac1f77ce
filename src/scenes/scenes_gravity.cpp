// Scenes that need an external body force (DESIGN §6, METHODS §6.8b, §6.10, §6.12): the Keplerian
// ring about a point mass, the isothermal atmosphere and the Rayleigh-Taylor instability in uniform
// gravity. Each turns on only the gravity module it needs; the options can still override it.
#include <algorithm>
#include <cmath>
#include <vector>

#include "sph/arrangement.hpp"
#include "sph/scene.hpp"

namespace sph {

namespace {

constexpr double kTwoPi = 6.283185307179586;

/// Inward radial acceleration of the (softened) point mass at radius r.
double point_gravity(const Config &cfg, double r) {
  const double e2 = cfg.gravity_softening * cfg.gravity_softening;
  return cfg.gravity_mass * r / std::pow(r * r + e2, 1.5);
}

// ---------------------------------------------------------------------------------------------
/// Keplerian ring (METHODS §6.10): 2-D, point mass GM at the origin, isothermal gas on concentric
/// rings of spacing dr with about r dphi = dr between particles. Variant "gaussian" (default):
/// surface density exp(-(r-1)^2 / (2 w^2)), w = 0.1, truncated at 3.03 w (Sigma = 0.01), with
/// the pressure-corrected rotation; variant "annulus": uniform surface density in 0.5 <= r <= 1.5
/// on Kepler orbits. -scene_resolution R sets the peak spacing (Gaussian 4w/R, equal-mass
/// particles with spacing growing as Sigma^-1/2 outwards; annulus 1/R), -scene_amplitude the
/// sound speed (default 0.05 v_K(1)).
class RingScene : public Scene {
public:
  struct Ring {
    double r, m, phase, dr;
    int n;
    std::int64_t id0;
  };
  const char *name() const override { return "ring"; }
  const char *description() const override { return "Keplerian ring about a point mass, isothermal, 2-D"; }
  std::vector<std::string> variants() const override { return {"gaussian", "annulus"}; }
  SceneDefaults defaults(const std::string &) const override {
    SceneDefaults d;
    d.dim = 2;
    d.resolution = 32;
    d.t_end = 20 * kTwoPi;
    d.diagnostics_interval = kTwoPi / 10;
    d.gravity = Gravity::Point;
    d.gravity_mass = 1.0;
    // Plummer softening well inside the ring (v_K(1) changes by 0.2%, the equilibrium uses the same
    // softened force): a particle thrown inwards once the ring breaks then passes the centre in steps
    // of ~5e-3 instead of sqrt(r^3)-short ones, and is not flung out by an unresolved pericentre.
    d.gravity_softening = 0.05;
    d.isothermal = true;
    d.h_max = 0.25; // particles thrown out of the ring must not grow a support the halo cannot hold
    return d;
  }
  PetscErrorCode check(MPI_Comm comm, const Config &cfg) const override {
    PetscFunctionBeginUser;
    PetscCheck(cfg.dim == 2, comm, PETSC_ERR_USER, "-scene ring is 2-D (-dim 2)");
    PetscCheck(cfg.gravity == Gravity::Point, comm, PETSC_ERR_USER,
               "-scene ring needs the point-mass potential (-gravity point)");
    PetscCheck(cfg.resolution >= 4, comm, PETSC_ERR_USER, "-scene_resolution %d: the ring needs >= 4 rings",
               cfg.resolution);
    if (gaussian(cfg))
      PetscCheck(width(cfg) > 0 && 1 - kTruncate * width(cfg) > 0.05, comm, PETSC_ERR_USER,
                 "-scene_width %g: the Gaussian ring width must lie in (0, %.4f) (the ring must not reach the centre)",
                 width(cfg), 0.95 / kTruncate);
    else
      PetscCheck(taper(cfg) >= 0 && kInner - kTruncate * taper(cfg) > 0.05, comm, PETSC_ERR_USER,
                 "-scene_width %g: the annulus edge taper must lie in [0, %.4f) (the disc must not reach the centre)",
                 taper(cfg), (kInner - 0.05) / kTruncate);
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  bool rotation_equilibrium() const override { return true; }
  Box box(const Config &) const override {
    Box b;
    for (int a = 0; a < 2; ++a) b.lo[a] = -2.5, b.length[a] = 5.0, b.boundary[a] = Box::Boundary::Open;
    return b;
  }
  static constexpr double kTruncate = 3.03; // Gaussian truncated where Sigma = 0.01
  /// Gaussian width w (-scene_width, default 0.1).
  static double width(const Config &cfg) { return cfg.scene_width >= 0 ? cfg.scene_width : 0.1; }
  static bool gaussian(const Config &cfg) { return cfg.scene_variant != "annulus"; }
  static double sound_speed(const Config &cfg) { return cfg.scene_amplitude > 0 ? cfg.scene_amplitude : 0.05; }
  /// Annulus: Sigma = 1 on [kInner, kOuter]; with -scene_width t > 0, Gaussian tapers of width t
  /// beyond both edges (truncated like the ring) instead of the sharp edges.
  static constexpr double kInner = 0.5, kOuter = 1.5;
  static double taper(const Config &cfg) { return cfg.scene_width > 0 ? cfg.scene_width : 0.0; }
  static double sigma(const Config &cfg, double r) {
    if (gaussian(cfg)) return std::exp(-(r - 1) * (r - 1) / (2 * width(cfg) * width(cfg)));
    const double t = taper(cfg), d = r < kInner ? kInner - r : r > kOuter ? r - kOuter : 0.0;
    return t > 0 ? std::exp(-d * d / (2 * t * t)) : 1.0;
  }
  /// d ln Sigma / dr
  static double dlnsigma(const Config &cfg, double r) {
    if (gaussian(cfg)) return -(r - 1) / (width(cfg) * width(cfg));
    const double t = taper(cfg);
    if (!(t > 0)) return 0.0;
    return r < kInner ? (kInner - r) / (t * t) : r > kOuter ? -(r - kOuter) / (t * t) : 0.0;
  }
  /// Particle spacing where the surface density peaks (Gaussian: 4 w / R; annulus: 1 / R).
  static double spacing(const Config &cfg) { return (gaussian(cfg) ? 4 * width(cfg) : 1.0) / cfg.resolution; }
  /// Rotation speed in radial equilibrium: v^2 / r = g(r) + (1/Sigma) dP/dr with P = c^2 Sigma.
  static double v_equilibrium(const Config &cfg, double r) {
    const double c = sound_speed(cfg);
    const double press = c * c * dlnsigma(cfg, r);
    return std::sqrt(std::max(0.0, r * (point_gravity(cfg, r) + press)));
  }
  /// Ring edges: annulus, uniform spacing over [0.5, 1.5]; Gaussian, equal-mass particles with the
  /// local spacing s0 / sqrt(Sigma): edges where xi(x) = int_0^x sqrt(Sigma) / s0 is a half-integer
  /// multiple, xi(x) = w sqrt(pi) erf(x / 2w) / s0 (x = r - 1).
  static std::vector<double> edges(const Config &cfg) {
    const double s0 = spacing(cfg);
    std::vector<double> e;
    if (!gaussian(cfg) && !(taper(cfg) > 0)) {
      for (int k = 0; k <= cfg.resolution; ++k) e.push_back(kInner + k * s0);
      return e;
    }
    if (!gaussian(cfg)) { // tapered annulus: xi(r) = int sqrt(Sigma) / s0 tabulated, edges at equal steps of xi
      const double lo = kInner - kTruncate * taper(cfg), hi = kOuter + kTruncate * taper(cfg);
      const int nt = 200000;
      std::vector<double> xi(nt + 1, 0.0);
      const double dr = (hi - lo) / nt;
      for (int k = 0; k < nt; ++k) {
        const double a = lo + k * dr;
        xi[k + 1] = xi[k] + dr * (std::sqrt(sigma(cfg, a)) + 4 * std::sqrt(sigma(cfg, a + 0.5 * dr)) +
                                  std::sqrt(sigma(cfg, a + dr))) / (6 * s0);
      }
      const int n = std::max(1, static_cast<int>(std::lround(xi[nt])));
      e.push_back(lo);
      int k = 0;
      for (int j = 1; j < n; ++j) {
        const double target = xi[nt] * j / n;
        while (xi[k + 1] < target) ++k;
        e.push_back(lo + dr * (k + (target - xi[k]) / (xi[k + 1] - xi[k])));
      }
      e.push_back(hi);
      return e;
    }
    const double scale = width(cfg) * std::sqrt(M_PI) / s0;
    const double xi_max = scale * std::erf(kTruncate / 2);
    const int n = static_cast<int>(std::floor(xi_max));
    for (int j = -n; j <= n; j += 1) {
      // invert xi(x) = j by Newton on erf
      const double target = j / scale; // erf(x / 2w)
      double z = 0;
      for (int it = 0; it < 60; ++it) {
        const double f = std::erf(z) - target, df = 2 / std::sqrt(M_PI) * std::exp(-z * z);
        z -= f / df;
        if (std::fabs(f) < 1e-15) break;
      }
      e.push_back(1 + 2 * width(cfg) * z);
    }
    return e;
  }
  static std::vector<Ring> rings(const Config &cfg) {
    const std::vector<double> e = edges(cfg);
    std::vector<Ring> out;
    std::int64_t id = 0;
    for (size_t k = 0; k + 1 < e.size(); ++k) {
      Ring g;
      const double dr = e[k + 1] - e[k];
      g.r = 0.5 * (e[k] + e[k + 1]);
      g.n = std::max(8, static_cast<int>(std::lround(kTwoPi * g.r / dr)));
      g.m = sigma(cfg, g.r) * dr * kTwoPi * g.r / g.n;
      g.dr = dr;
      g.phase = (k % 2) * 0.5 * kTwoPi / g.n; // staggered rings
      g.id0 = id;
      id += g.n;
      out.push_back(g);
    }
    return out;
  }
  void generate(const Config &cfg, const Box &, const Emit &emit) const override {
    const double c = sound_speed(cfg);
    for (const Ring &g : rings(cfg)) {
      const double v = v_equilibrium(cfg, g.r);
      for (int i = 0; i < g.n; ++i) {
        const double phi = g.phase + kTwoPi * i / g.n;
        ParticleInit p;
        p.x[0] = g.r * std::cos(phi), p.x[1] = g.r * std::sin(phi);
        p.v[0] = -v * std::sin(phi), p.v[1] = v * std::cos(phi);
        p.m = g.m;
        p.u = c * c / (cfg.gamma - 1.0); // isothermal: c^2 = (gamma - 1) u
        p.H = support_guess(cfg, g.dr);
        p.id = g.id0 + i;
        emit(p);
      }
    }
  }
  struct Measure {
    double rms_dev = 0, displaced = 0, var_r = 0, L = 0, alpha = 0;
    double drift = 0, drift_dr = 0; // rms of r - r0, in length units and in units of the ring spacing
  };
  PetscErrorCode measure(MPI_Comm comm, const Config &cfg, const ParticleView &p, Measure *out) const {
    PetscFunctionBeginUser;
    const std::vector<Ring> rs = rings(cfg);
    double s[10] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    for (int i = 0; i < p.n; ++i) {
      const double X = p.x[2 * i], Y = p.x[2 * i + 1], r = std::hypot(X, Y);
      const double vphi = r > 0 ? (X * p.v[2 * i + 1] - Y * p.v[2 * i]) / r : 0.0;
      // the ring this particle started on (ids are contiguous per ring)
      auto it = std::upper_bound(rs.begin(), rs.end(), p.id[i],
                                 [](std::int64_t id, const Ring &g) { return id < g.id0; });
      const Ring &g0 = it == rs.begin() ? rs.front() : *(it - 1);
      const double r0 = g0.r;
      const double dev = r > 0 ? vphi / std::sqrt(r * point_gravity(cfg, r)) - 1 : 1.0; // against v_K
      s[0] += dev * dev, s[1] += 1;
      s[2] += std::fabs(r - r0) > 3 * g0.dr;
      s[3] += p.m[i], s[4] += p.m[i] * r, s[5] += p.m[i] * r * r;
      s[6] += p.m[i] * (X * p.v[2 * i + 1] - Y * p.v[2 * i]);
      s[7] += p.alpha ? p.alpha[i] : 0.0;
      s[8] += (r - r0) * (r - r0), s[9] += (r - r0) * (r - r0) / (g0.dr * g0.dr);
    }
    PetscCall(global_sum(comm, s, 10));
    const double mean = s[4] / s[3];
    out->rms_dev = std::sqrt(s[0] / s[1]);
    out->displaced = s[2] / s[1];
    out->var_r = s[5] / s[3] - mean * mean;
    out->L = s[6];
    out->alpha = s[7] / s[1];
    out->drift = std::sqrt(s[8] / s[1]), out->drift_dr = std::sqrt(s[9] / s[1]);
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  static bool broken(const Measure &m) { return m.rms_dev > 0.1 || m.displaced > 0.1; }
  // History of the run (collective values, identical on every rank), accumulated sample by sample:
  // the break times, the angular-momentum drift, the mean alpha and the sums of the least-squares fit
  // of var(r) against t over the samples up to the break (ring-spreading nu_eff).
  static constexpr double kSustain = 0.25 * kTwoPi; // a quarter orbit
  mutable double t_last_ = -1, L0_ = 0, L_drift_max_ = 0, t_break_ = -1, alpha_sum_ = 0, rows_ = 0;
  mutable double fit_[5] = {0, 0, 0, 0, 0}; // n, sum t, sum var, sum t^2, sum t var
  mutable SustainedBreak sustained_;
  std::vector<std::pair<std::string, double *>> history_fields() const override {
    return {{"RingLastSample", &t_last_},
            {"RingL0", &L0_},
            {"RingLDriftMax", &L_drift_max_},
            {"RingBreak", &t_break_},
            {"RingAlphaSum", &alpha_sum_},
            {"RingSamples", &rows_},
            {"RingFitN", &fit_[0]},
            {"RingFitT", &fit_[1]},
            {"RingFitV", &fit_[2]},
            {"RingFitTT", &fit_[3]},
            {"RingFitTV", &fit_[4]},
            {"RingRunStart", &sustained_.run_start},
            {"RingSustained", &sustained_.found}};
  }
  PetscErrorCode record(MPI_Comm comm, const Config &cfg, const ParticleView &p, double t, Measure *m) const {
    PetscFunctionBeginUser;
    PetscCall(measure(comm, cfg, p, m));
    if (rows_ > 0 && t <= t_last_) PetscFunctionReturn(PETSC_SUCCESS); // already recorded
    if (rows_ == 0) L0_ = m->L;
    t_last_ = t;
    L_drift_max_ = std::max(L_drift_max_, std::fabs(m->L - L0_) / std::fabs(L0_));
    const bool b = broken(*m);
    if (t_break_ < 0 && b) t_break_ = t;
    sustained_.add(t, b, kSustain);
    if (t_break_ < 0 || t <= t_break_) {
      const double v = m->var_r;
      fit_[0] += 1, fit_[1] += t, fit_[2] += v, fit_[3] += t * t, fit_[4] += t * v;
    }
    alpha_sum_ += m->alpha, rows_ += 1;
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscErrorCode timeseries(MPI_Comm comm, const Config &cfg, const Box &, const ParticleView &p, double t,
                            SeriesRow &row) const override {
    PetscFunctionBeginUser;
    Measure m;
    PetscCall(record(comm, cfg, p, t, &m));
    row.push_back({"orbits", t / kTwoPi});
    row.push_back({"rms_vphi_deviation", m.rms_dev});
    row.push_back({"displaced_fraction", m.displaced});
    // particle migration: the 3 dr criterion counts it in units of the spacing, which SPH's particle-scale
    // noise also scales with; in length units it shows whether the ring as a fluid moves
    row.push_back({"radial_displacement_rms", m.drift});
    row.push_back({"radial_displacement_rms_over_dr", m.drift_dr});
    row.push_back({"radial_variance", m.var_r});
    row.push_back({"angular_momentum_rel_drift", std::fabs(m.L - L0_) / std::fabs(L0_)});
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscErrorCode diagnostics(MPI_Comm comm, const Config &cfg, const Box &, const ParticleView &p, double t,
                             Json &errors) const override {
    PetscFunctionBeginUser;
    Measure m;
    PetscCall(record(comm, cfg, p, t, &m));
    const double orbits = t / kTwoPi;
    // Ring-spreading viscosity: a narrow viscous ring spreads as var(r) = var0 + 6 nu t (the
    // Lynden-Bell & Pringle solution near r0); least-squares slope while the ring is intact.
    const double sw = fit_[0], st = fit_[1], sv = fit_[2], stt = fit_[3], stv = fit_[4];
    const double den = sw * stt - st * st;
    const double slope = sw > 2 && den > 0 ? (sw * stv - st * sv) / den : 0.0;
    errors.set("orbits", orbits);
    errors.set("intact", t_break_ < 0);
    errors.set("survival_orbits", (t_break_ < 0 ? t : t_break_) / kTwoPi);
    // the same criterion held for a quarter orbit (or to the end of the run): one particle on an
    // eccentric orbit can lift the rms v_phi deviation past 0.1 for a single output
    const double t_sustained = sustained_.time();
    errors.set("survival_orbits_sustained", (t_sustained < 0 ? t : t_sustained) / kTwoPi);
    errors.set("rms_vphi_deviation", m.rms_dev);
    errors.set("displaced_fraction", m.displaced);
    errors.set("radial_displacement_rms", m.drift);
    errors.set("radial_displacement_rms_over_dr", m.drift_dr);
    errors.set("nu_eff", slope / 6.0);
    errors.set("angular_momentum_rel_drift_max", L_drift_max_);
    errors.set("angular_momentum_drift_per_orbit", orbits > 0 ? L_drift_max_ / orbits : 0.0);
    errors.set("alpha_mean", m.alpha);
    errors.set("alpha_mean_over_run", rows_ > 0 ? alpha_sum_ / rows_ : 0.0);
    errors.set("sound_speed", sound_speed(cfg));
    errors.set("ring_spacing", spacing(cfg));
    if (gaussian(cfg)) errors.set("ring_width", width(cfg));
    else if (taper(cfg) > 0) errors.set("edge_taper", taper(cfg));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
};

// ---------------------------------------------------------------------------------------------
/// Shared by the uniform-gravity scenes: the vertical axis is the last one; fluid fills
/// [0, 1] along it, with layers of fixed particles (2.2 kernel supports) beyond both walls that
/// continue the initial profile. Lattice of spacing 1/R, particle masses rho(y) dx^d.
struct Layered {
  static int layers(const Config &cfg) {
    const double dx = 1.0 / cfg.resolution;
    return static_cast<int>(std::ceil(2.2 * support_guess(cfg, dx) / dx));
  }
  static Box box(const Config &cfg, double width) {
    Box b;
    const int v = cfg.dim - 1, nl = layers(cfg);
    const double dx = 1.0 / cfg.resolution;
    for (int a = 0; a < v; ++a) b.length[a] = width;
    b.lo[v] = -nl * dx, b.length[v] = 1 + 2 * nl * dx, b.boundary[v] = Box::Boundary::Open;
    return b;
  }
  /// Ids run row by row (horizontal axes fastest) from the bottom wall: the lattice site of id,
  /// and whether it is a wall particle.
  static bool site(const Config &cfg, double width, std::int64_t id, double x[3]) {
    const int R = cfg.resolution, v = cfg.dim - 1;
    const double dx = 1.0 / R;
    const std::int64_t nh = std::max(1L, std::lround(width * R));
    const std::int64_t nx = v >= 1 ? nh : 1, ny = v >= 2 ? nh : 1;
    const std::int64_t i = id % nx, j = (id / nx) % ny, k = id / (nx * ny) - layers(cfg);
    x[0] = x[1] = x[2] = 0;
    if (v >= 1) x[0] = (i + 0.5) * dx;
    if (v >= 2) x[1] = (j + 0.5) * dx;
    x[v] = (k + 0.5) * dx;
    return k < 0 || k >= R;
  }
  /// As site(), with the fluid's sites placed by -scene_arrangement (2-D: the nh x R fluid region;
  /// the wall layers stay on the lattice): where the particle of id starts.
  static bool arranged_site(const Config &cfg, double width, std::int64_t id, double x[3]) {
    const bool fixed = site(cfg, width, id, x);
    const Arrangement &arr = Arrangement::of(cfg);
    if (fixed || arr.is_lattice() || cfg.dim != 2) return fixed;
    const std::int64_t nh = std::max(1L, std::lround(width * cfg.resolution));
    double d[3];
    site_offset(arr, id % nh, id / nh - layers(cfg), nh, cfg.resolution, d);
    for (int a = 0; a < 2; ++a) x[a] += d[a] / cfg.resolution;
    return fixed;
  }
  /// f(x, fixed, id) for every lattice site of the fluid and the walls.
  template <class F> static void sites(const Config &cfg, double width, F &&f) {
    const std::int64_t nh = std::max(1L, std::lround(width * cfg.resolution));
    const std::int64_t per_row = cfg.dim >= 2 ? (cfg.dim >= 3 ? nh * nh : nh) : 1;
    const std::int64_t n = per_row * (cfg.resolution + 2 * layers(cfg));
    for (std::int64_t id = 0; id < n; ++id) {
      double x[3];
      const bool fixed = arranged_site(cfg, width, id, x);
      f(x, fixed, id);
    }
  }
};

// ---------------------------------------------------------------------------------------------
/// Isothermal atmosphere (METHODS §6.8b): rho = exp(-y / H_s) in uniform gravity g = c^2 / H_s
/// along -y (the last axis), c = 1, H_s = 0.5, between fixed-particle walls at y = 0 and 1; it
/// must stay static. Horizontal axes periodic, width 1/4.
class AtmosphereScene : public Scene {
public:
  const char *name() const override { return "atmosphere"; }
  const char *description() const override {
    return "isothermal stratified layer in uniform gravity between fixed-particle walls";
  }
  static constexpr double kScale = 0.5, kWidth = 0.25;
  SceneDefaults defaults(const std::string &) const override {
    SceneDefaults d;
    d.dim = 2;
    d.resolution = 64;
    d.t_end = 10.0; // ten sound crossings of the unit height at c = 1
    d.diagnostics_interval = 0.25;
    d.gravity = Gravity::Uniform;
    d.gravity_down = 1.0 / kScale; // along -(last axis), whatever -dim is
    // The settings that keep it static (options/atmosphere.opts): the M4 square lattice is unstable
    // under the load, and with Balsara or Cullen-Dehnen the first fluid row slides on the wall.
    d.kernel = KernelType::WendlandC4;
    d.eta = 1.6;
    d.av_switch = AVSwitch::None;
    d.isothermal = true;
    return d;
  }
  static double g(const Config &cfg) { return -cfg.gravity_g[cfg.dim - 1]; }
  PetscErrorCode check(MPI_Comm comm, const Config &cfg) const override {
    PetscFunctionBeginUser;
    PetscCheck(cfg.gravity == Gravity::Uniform, comm, PETSC_ERR_USER,
               "-scene atmosphere needs uniform gravity (-gravity uniform)");
    PetscCheck(g(cfg) > 0, comm, PETSC_ERR_USER,
               "-gravity_g: the atmosphere needs gravity pointing down the last axis (component %d < 0)",
               cfg.dim - 1);
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  static double scale_height(const Config &cfg) { return 1.0 / g(cfg); } // H_s = c^2 / g, c = 1
  Box box(const Config &cfg) const override { return Layered::box(cfg, kWidth); }
  void generate(const Config &cfg, const Box &, const Emit &emit) const override {
    const double dx = 1.0 / cfg.resolution, vol = std::pow(dx, cfg.dim), Hs = scale_height(cfg);
    Layered::sites(cfg, kWidth, [&](const double *x, bool fixed, std::int64_t id) {
      ParticleInit p;
      for (int a = 0; a < 3; ++a) p.x[a] = x[a];
      p.m = std::exp(-x[cfg.dim - 1] / Hs) * vol;
      p.u = 1.0 / (cfg.gamma - 1.0); // c^2 = (gamma - 1) u = 1
      p.H = support_guess(cfg, dx);
      p.id = id;
      p.fixed = fixed;
      emit(p);
    });
  }
  static PetscErrorCode measure(MPI_Comm comm, const Config &cfg, const ParticleView &p, double *vmax,
                                double *crossed, double *l1) {
    PetscFunctionBeginUser;
    const int v = p.dim - 1;
    double mx = 0, s[3] = {0, 0, 0};
    for (int i = 0; i < p.n; ++i) {
      if (p.fixed[i] != 0) continue;
      double v2 = 0;
      for (int a = 0; a < p.dim; ++a) v2 += p.v[p.dim * i + a] * p.v[p.dim * i + a];
      mx = std::max(mx, std::sqrt(v2));
      const double y = p.x[p.dim * i + v];
      s[0] += y < 0 || y > 1;
      s[1] += std::fabs(p.rho[i] / std::exp(-y / scale_height(cfg)) - 1), s[2] += 1;
    }
    PetscCall(global_max(comm, &mx, 1));
    PetscCall(global_sum(comm, s, 3));
    *vmax = mx, *crossed = s[0], *l1 = s[1] / s[2];
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  mutable double vmax_run_ = 0;
  std::vector<std::pair<std::string, double *>> history_fields() const override {
    return {{"AtmosphereMaxSpeed", &vmax_run_}};
  }
  PetscErrorCode timeseries(MPI_Comm comm, const Config &cfg, const Box &, const ParticleView &p, double,
                            SeriesRow &row) const override {
    PetscFunctionBeginUser;
    double vm = 0, cr = 0, l1 = 0;
    PetscCall(measure(comm, cfg, p, &vm, &cr, &l1));
    vmax_run_ = std::max(vmax_run_, vm);
    row.push_back({"max_speed_over_c", vm}), row.push_back({"crossed_walls", cr}), row.push_back({"density_L1", l1});
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscErrorCode diagnostics(MPI_Comm comm, const Config &cfg, const Box &, const ParticleView &p, double t,
                             Json &errors) const override {
    PetscFunctionBeginUser;
    double vm = 0, cr = 0, l1 = 0;
    PetscCall(measure(comm, cfg, p, &vm, &cr, &l1));
    errors.set("max_speed_over_c", vm);
    errors.set("max_speed_over_c_during_run", std::max(vmax_run_, vm));
    errors.set("crossed_walls", cr);
    errors.set("density_L1_rel", l1);
    errors.set("sound_crossings", t);
    errors.set("scale_height", scale_height(cfg));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
};

// ---------------------------------------------------------------------------------------------
/// Rayleigh-Taylor instability (METHODS §6.12): [0, 1/2] x [0, 1], periodic in x, fixed-particle
/// walls at y = 0 and 1; rho = 2 above y = 1/2, 1 below (tanh width 0.025), g = -0.5 y, hydrostatic
/// pressure from P_0 = 2.5, gamma = 1.4, single-mode velocity perturbation of amplitude 0.025.
/// The lattice has spacing 1/R on both sides (masses rho(y) dx^2). With M4 at eta = 1.2348 (13
/// neighbours in 2-D) the interface locks after ~2 dx; Wendland C4 at eta = 1.6 lets the mode grow.
class RayleighTaylorScene : public Scene {
public:
  const char *name() const override { return "rt"; }
  const char *description() const override { return "Rayleigh-Taylor instability, 2-D, fixed-particle walls"; }
  bool arranges() const override { return true; } // the fluid; the walls stay on the lattice
  static constexpr double kWidth = 0.5, kDelta = 0.025, kP0 = 2.5;
  SceneDefaults defaults(const std::string &) const override {
    SceneDefaults d;
    d.dim = 2;
    d.resolution = 64;
    d.gamma = 1.4;
    d.t_end = 3.0;
    d.diagnostics_interval = 0.1;
    d.gravity = Gravity::Uniform;
    d.gravity_g[1] = -0.5;
    return d;
  }
  PetscErrorCode check(MPI_Comm comm, const Config &cfg) const override {
    PetscFunctionBeginUser;
    PetscCheck(cfg.dim == 2, comm, PETSC_ERR_USER, "-scene rt is 2-D (-dim 2)");
    PetscCheck(cfg.gravity == Gravity::Uniform && cfg.gravity_g[1] < 0, comm, PETSC_ERR_USER,
               "-scene rt needs uniform gravity along -y (-gravity uniform -gravity_g 0,-0.5)");
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  static double rho(double y) { return 1.5 + 0.5 * std::tanh((y - 0.5) / kDelta); }
  /// Perturbation amplitude (-scene_amplitude, default 0.025; 0 gives the unperturbed equilibrium).
  static double amplitude(const Config &cfg) { return cfg.scene_amplitude >= 0 ? cfg.scene_amplitude : 0.025; }
  /// P(y) = P_0 - g_y-magnitude * integral_{1/2}^{y} rho (analytic integral of the tanh profile).
  static double pressure(const Config &cfg, double y) {
    const double g = -cfg.gravity_g[1];
    const double I = 1.5 * (y - 0.5) + 0.5 * kDelta * std::log(std::cosh((y - 0.5) / kDelta));
    return kP0 - g * I;
  }
  Box box(const Config &cfg) const override { return Layered::box(cfg, kWidth); }
  void generate(const Config &cfg, const Box &, const Emit &emit) const override {
    const double dx = 1.0 / cfg.resolution;
    Layered::sites(cfg, kWidth, [&](const double *x, bool fixed, std::int64_t id) {
      ParticleInit p;
      p.x[0] = x[0], p.x[1] = x[1];
      const double y = x[1], r = rho(y);
      p.m = r * dx * dx;
      p.u = pressure(cfg, y) / ((cfg.gamma - 1.0) * r);
      p.H = support_guess(cfg, dx);
      p.id = id;
      p.fixed = fixed;
      if (!fixed && y > 0.3 && y < 0.7)
        p.v[1] = amplitude(cfg) * (1 + std::cos(8 * M_PI * (x[0] + 0.25))) * (1 + std::cos(5 * M_PI * (y - 0.5))) / 4;
      emit(p);
    });
  }
  /// Bubble height (light fluid above y = 1/2) and spike depth (heavy fluid below it), and the
  /// amplitude of the seeded mode: 2 <(y - y0) cos(8 pi (x0 + 1/4))> over the particles that
  /// started within 0.06 of the interface. Ids run row by row from the bottom wall, so the initial
  /// lattice site (x0, y0) follows from the id.
  static PetscErrorCode heights(MPI_Comm comm, const Config &cfg, const ParticleView &p, double *bubble,
                                double *spike, double *mode) {
    PetscFunctionBeginUser;
    double mx[2] = {0, 0}, s[2] = {0, 0};
    for (int i = 0; i < p.n; ++i) {
      if (p.fixed[i] != 0) continue;
      double x0[3];
      Layered::arranged_site(cfg, kWidth, p.id[i], x0);
      const double y0 = x0[1], y = p.x[2 * i + 1];
      if (y0 < 0.5) mx[0] = std::max(mx[0], y - 0.5);
      else mx[1] = std::max(mx[1], 0.5 - y);
      if (std::fabs(y0 - 0.5) < 0.06) s[0] += 2 * (y - y0) * std::cos(8 * M_PI * (x0[0] + 0.25)), s[1] += 1;
    }
    PetscCall(global_max(comm, mx, 2));
    PetscCall(global_sum(comm, s, 2));
    *bubble = mx[0], *spike = mx[1], *mode = s[1] > 0 ? s[0] / s[1] : 0.0;
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscErrorCode timeseries(MPI_Comm comm, const Config &cfg, const Box &, const ParticleView &p, double,
                            SeriesRow &row) const override {
    PetscFunctionBeginUser;
    double b = 0, s = 0, m = 0;
    PetscCall(heights(comm, cfg, p, &b, &s, &m));
    row.push_back({"bubble_height", b}), row.push_back({"spike_depth", s}), row.push_back({"mode_amplitude", m});
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscErrorCode diagnostics(MPI_Comm comm, const Config &cfg, const Box &, const ParticleView &p, double,
                             Json &errors) const override {
    PetscFunctionBeginUser;
    double b = 0, s = 0, m = 0;
    PetscCall(heights(comm, cfg, p, &b, &s, &m));
    errors.set("bubble_height", b);
    errors.set("spike_depth", s);
    errors.set("mode_amplitude", m);
    PetscFunctionReturn(PETSC_SUCCESS);
  }
};

} // namespace

std::unique_ptr<Scene> make_ring_scene() { return std::unique_ptr<Scene>(new RingScene); }
std::unique_ptr<Scene> make_atmosphere_scene() { return std::unique_ptr<Scene>(new AtmosphereScene); }
std::unique_ptr<Scene> make_rt_scene() { return std::unique_ptr<Scene>(new RayleighTaylorScene); }

} // namespace sph
