// The scenes that judge formulations and dissipation (METHODS §6): contact discontinuities
// (square, contact), shear flows (kh, gresho, shear, blob) and shocks (sedov, noh). Each writes its
// diagnostic into summary.json and, where it evolves, into timeseries.csv.
#include <algorithm>
#include <cmath>
#include <vector>

#include "sph/arrangement.hpp"
#include "sph/scene.hpp"

namespace sph {

namespace {

double eos_u(const Config &cfg, double P, double rho) { return P / ((cfg.gamma - 1.0) * rho); }

/// The dense region of a 2-D contrast scene (square, contact) at -scene_contrast C (default 4): with
/// equal masses (by_spacing) on round(sqrt(C) R) sites per unit length, its density what that gives;
/// otherwise on the outer lattice (R), its masses C times the outer ones.
void dense_lattice(const Config &cfg, bool by_spacing, int *n, double *rho) {
  const double C = cfg.scene_contrast > 0 ? cfg.scene_contrast : 4.0;
  const int R = cfg.resolution;
  if (!by_spacing) {
    *n = R, *rho = C;
    return;
  }
  *n = std::max(1, static_cast<int>(std::lround(std::sqrt(C) * R)));
  *rho = (static_cast<double>(*n) / R) * (static_cast<double>(*n) / R);
}

// ---------------------------------------------------------------------------------------------
/// Saitoh & Makino (2013) square (METHODS §6.7): a static dense square in pressure equilibrium.
/// Variant "mass" is the peer setup (one lattice at i/R, masses 4/N inside, 1/N outside); variant
/// "spacing" uses equal masses (inner lattice spacing halved). Particles of the square come first
/// (ids below n_inside) so their fate can be followed.
class SquareScene : public Scene {
public:
  const char *name() const override { return "square"; }
  bool arranges() const override { return true; }
  const char *description() const override { return "dense square (rho 4 in rho 1) in pressure equilibrium, 2-D"; }
  std::vector<std::string> variants() const override { return {"mass", "spacing"}; }
  std::vector<std::string> parameters() const override { return {"-scene_contrast"}; }
  bool boosts() const override { return true; }
  SceneDefaults defaults(const std::string &) const override {
    SceneDefaults d;
    d.dim = 2;
    d.resolution = 128;
    d.t_end = 4.0;
    d.diagnostics_interval = 0.1;
    return d;
  }
  PetscErrorCode check(MPI_Comm comm, const Config &cfg) const override {
    PetscFunctionBeginUser;
    PetscCheck(cfg.dim == 2, comm, PETSC_ERR_USER, "-scene square is 2-D (-dim 2)");
    PetscCheck(cfg.resolution % 4 == 0, comm, PETSC_ERR_USER, "-scene_resolution %d: square needs a multiple of 4",
               cfg.resolution);
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  Box box(const Config &) const override { return Box{}; }
  static bool inside(double x, double y) { return x > 0.25 && x < 0.75 && y > 0.25 && y < 0.75; }
  void generate(const Config &cfg, const Box &, const Emit &emit) const override {
    const int R = cfg.resolution;
    const double P = 2.5;
    std::int64_t id = 0;
    auto make = [&](double x, double y, double m, double rho, double dx) {
      ParticleInit p;
      p.x[0] = x, p.x[1] = y;
      p.m = m;
      p.u = eos_u(cfg, P, rho);
      p.H = support_guess(cfg, dx);
      p.id = id++;
      emit(p);
    };
    const double N = static_cast<double>(R) * R;
    const Arrangement &arr = Arrangement::of(cfg);
    int n2 = 0;
    double rho_in = 0;
    dense_lattice(cfg, cfg.scene_variant == "spacing", &n2, &rho_in);
    if (cfg.scene_variant == "spacing") { // inner lattice, spacing 1/n2 (1/(2R) by default), equal masses 1/N
      for (int pass = 0; pass < 2; ++pass)
        for (int j = 0; j < (pass ? R : n2); ++j)
          for (int i = 0; i < (pass ? R : n2); ++i) {
            double x, y;
            site(arr, i, j, pass ? R : n2, true, &x, &y);
            if (inside(x, y) != (pass == 0)) continue;
            make(x, y, 1.0 / N, pass ? 1.0 : rho_in, pass ? 1.0 / R : 1.0 / n2);
          }
    } else {
      for (int pass = 0; pass < 2; ++pass)
        for (int j = 0; j < R; ++j)
          for (int i = 0; i < R; ++i) {
            double x, y;
            site(arr, i, j, R, false, &x, &y);
            const bool in = inside(x, y);
            if (in != (pass == 0)) continue;
            make(x, y, in ? rho_in / N : 1.0 / N, in ? rho_in : 1.0, 1.0 / R);
          }
    }
  }
  /// Site (i, j) of an n x n lattice at (i + 1/2)/n (centred) or i/n, moved by the arrangement.
  static void site(const Arrangement &arr, int i, int j, int n, bool centred, double *x, double *y) {
    double d[3];
    site_offset(arr, i, j, n, n, d);
    const double c = centred ? 0.5 : 0.0;
    *x = (i + c) / n, *y = (j + c) / n;
    if (!arr.is_lattice()) *x += d[0] / n, *y += d[1] / n;
  }
  static long long n_inside(const Config &cfg) {
    const Arrangement &arr = Arrangement::of(cfg);
    const bool spacing = cfg.scene_variant == "spacing";
    int n = 0; // the square's lattice: its own with "spacing", the one lattice of "mass"
    double rho_in = 0;
    dense_lattice(cfg, spacing, &n, &rho_in);
    long long c = 0;
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        double x, y;
        site(arr, i, j, n, spacing, &x, &y);
        c += inside(x, y);
      }
    return c;
  }
  PetscErrorCode measure(MPI_Comm comm, const Config &cfg, const ParticleView &p, double t, double *dP, double *kept,
                         double *vmax) const {
    PetscFunctionBeginUser;
    const long long nin = n_inside(cfg);
    const double *V = cfg.scene_velocity;
    auto frame = [&](double x, int a) { // the position in the frame of -scene_velocity, in [0, 1)
      const double y = x - V[a] * t;
      return V[a] != 0 ? y - std::floor(y) : x;
    };
    double s[4] = {0, 0, 0, 0}, mx = 0;
    for (int i = 0; i < p.n; ++i) {
      s[0] += std::fabs(p.P[i] - 2.5) / 2.5;
      s[1] += 1;
      if (p.id[i] < nin) {
        s[2] += 1;
        s[3] += inside(frame(p.x[2 * i], 0), frame(p.x[2 * i + 1], 1));
      }
      mx = std::max(mx, std::hypot(p.v[2 * i] - cfg.scene_velocity[0], p.v[2 * i + 1] - cfg.scene_velocity[1]));
    }
    PetscCall(global_sum(comm, s, 4));
    PetscCall(global_max(comm, &mx, 1));
    *dP = s[0] / s[1], *kept = s[3] / s[2], *vmax = mx;
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscErrorCode timeseries(MPI_Comm comm, const Config &cfg, const Box &, const ParticleView &p, double t,
                            SeriesRow &row) const override {
    PetscFunctionBeginUser;
    double dP = 0, kept = 0, vmax = 0;
    PetscCall(measure(comm, cfg, p, t, &dP, &kept, &vmax));
    row.push_back({"mean_dP_over_P", dP}), row.push_back({"heavy_inside", kept}), row.push_back({"max_speed", vmax});
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscErrorCode diagnostics(MPI_Comm comm, const Config &cfg, const Box &, const ParticleView &p, double t,
                             Json &errors) const override {
    PetscFunctionBeginUser;
    double dP = 0, kept = 0, vmax = 0;
    PetscCall(measure(comm, cfg, p, t, &dP, &kept, &vmax));
    errors.set("mean_dP_over_P", dP);
    errors.set("heavy_inside_fraction", kept);
    errors.set("max_speed_over_c", vmax / std::sqrt(cfg.gamma * 2.5 / 1.0));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
};

// ---------------------------------------------------------------------------------------------
/// Kelvin-Helmholtz instability, 2-D periodic [0,1]^2 (METHODS §6.5). Variant "sharp" is the peer
/// setup: strip |y - 1/2| < 1/4 at rho 2, v_x = +1/2 from a lattice sqrt(2) R per unit length;
/// outside rho 1, v_x = -1/2 from a lattice R; equal masses, P = 2.5, and
/// v_y = 0.1 sin(4 pi x) [exp(-(y-1/4)^2/(2 s^2)) + exp(-(y-3/4)^2/(2 s^2))], s = 0.05/sqrt(2).
/// Variant "mcnally" is McNally, Lyra & Passy (2012): smooth layers of width L = 0.025 and
/// v_y = 0.01 sin(4 pi x), equal masses placed by the cumulative mass along y.
class KelvinHelmholtzScene : public Scene {
public:
  const char *name() const override { return "kh"; }
  bool arranges() const override { return true; }
  const char *description() const override { return "Kelvin-Helmholtz instability, 2-D (sharp or McNally)"; }
  std::vector<std::string> variants() const override { return {"sharp", "mcnally"}; }
  SceneDefaults defaults(const std::string &variant) const override {
    SceneDefaults d;
    d.dim = 2;
    d.resolution = 128;
    d.t_end = variant == "mcnally" ? 1.5 : 1.25;
    d.diagnostics_interval = 0.05;
    return d;
  }
  PetscErrorCode check(MPI_Comm comm, const Config &cfg) const override {
    PetscFunctionBeginUser;
    PetscCheck(cfg.dim == 2, comm, PETSC_ERR_USER, "-scene kh is 2-D (-dim 2)");
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  Box box(const Config &) const override { return Box{}; }
  // McNally profile (METHODS §6.5), continuous at the layer edges.
  static void mcnally(double y, double *rho, double *vx) {
    const double r1 = 1, r2 = 2, U1 = 0.5, U2 = -0.5, rm = 0.5 * (r1 - r2), Um = 0.5 * (U1 - U2), L = 0.025;
    if (y < 0.25) *rho = r1 - rm * std::exp((y - 0.25) / L), *vx = U1 - Um * std::exp((y - 0.25) / L);
    else if (y < 0.5) *rho = r2 + rm * std::exp((0.25 - y) / L), *vx = U2 + Um * std::exp((0.25 - y) / L);
    else if (y < 0.75) *rho = r2 + rm * std::exp((y - 0.75) / L), *vx = U2 + Um * std::exp((y - 0.75) / L);
    else *rho = r1 - rm * std::exp((0.75 - y) / L), *vx = U1 - Um * std::exp((0.75 - y) / L);
  }
  void generate(const Config &cfg, const Box &, const Emit &emit) const override {
    const int R = cfg.resolution;
    const double P = 2.5;
    std::int64_t id = 0;
    if (cfg.scene_variant == "mcnally") {
      // Columns of a lattice (R x R'), y placed so the cumulative mass matches (equal masses).
      const int ny = static_cast<int>(std::lround(R * 1.5)); // mean density 1.5
      const int nq = 20000;
      std::vector<double> cum(nq + 1, 0.0);
      for (int k = 0; k < nq; ++k) {
        double r0, r1, v;
        mcnally(static_cast<double>(k) / nq, &r0, &v);
        mcnally(static_cast<double>(k + 1) / nq, &r1, &v);
        cum[k + 1] = cum[k] + 0.5 * (r0 + r1) / nq;
      }
      const double mtot = cum[nq];
      const double m = mtot / (static_cast<double>(R) * ny);
      const Arrangement &arr = Arrangement::of(cfg);
      auto y_of = [&](double s) { // the height below which the mass fraction s of the box lies
        const double target = s * mtot;
        const int k = static_cast<int>(std::upper_bound(cum.begin(), cum.end(), target) - cum.begin()) - 1;
        const int kk = std::min(std::max(k, 0), nq - 1);
        return (kk + (target - cum[kk]) / (cum[kk + 1] - cum[kk])) / nq;
      };
      for (int j = 0; j < ny; ++j) {
        for (int i = 0; i < R; ++i) {
          // Lattice: staggered rows at the row's mass height; otherwise each site's own height, its
          // arranged position in mass coordinates (a glass stretched to the density profile).
          double d[3];
          site_offset(arr, i, j, R, ny, d);
          const double y = y_of(std::min(std::max((j + 0.5 + d[1]) / ny, 0.0), 1.0));
          double rho, vx;
          mcnally(y, &rho, &vx);
          ParticleInit p;
          const double x = arr.is_lattice() ? (i + 0.5 * (j % 2)) / R : (i + 0.5 + d[0]) / R; // staggered rows
          p.x[0] = x, p.x[1] = y;
          p.v[0] = vx;
          p.v[1] = 0.01 * std::sin(4 * kPi * x);
          p.m = m;
          p.u = eos_u(cfg, P, rho);
          p.H = support_guess(cfg, std::sqrt(m / rho));
          p.id = id++;
          emit(p);
        }
      }
      return;
    }
    const int Rin = static_cast<int>(std::lround(R * std::sqrt(2.0)));
    const Arrangement &arr = Arrangement::of(cfg);
    // The strip from the fine lattice (Rin per unit length), the rest from the coarse one (R): f(x, y,
    // strip, n) for every site kept, each placed by the arrangement.
    auto for_kept_sites = [&](auto &&f) {
      for (int pass = 0; pass < 2; ++pass) {
        const int n = pass ? R : Rin;
        for (int j = 0; j < n; ++j)
          for (int i = 0; i < n; ++i) {
            double d[3];
            site_offset(arr, i, j, n, n, d);
            const double x = (i + 0.5 + d[0]) / n, y = (j + 0.5 + d[1]) / n;
            const bool strip = std::fabs(y - 0.5) < 0.25;
            if (strip == (pass == 0)) f(x, y, strip, n);
          }
      }
    };
    long long nin = 0, nout = 0;
    for_kept_sites([&](double, double, bool strip, int) { (strip ? nin : nout) += 1; });
    const double m = 0.5 / static_cast<double>(nout); // equal masses; outer density exactly 1
    const double rho_in = m * static_cast<double>(nin) / 0.5;
    const double s = 0.05 / std::sqrt(2.0);
    auto vy = [&](double x, double y) {
      return 0.1 * std::sin(4 * kPi * x) *
             (std::exp(-(y - 0.25) * (y - 0.25) / (2 * s * s)) + std::exp(-(y - 0.75) * (y - 0.75) / (2 * s * s)));
    };
    for_kept_sites([&](double x, double y, bool strip, int n) {
      ParticleInit p;
      p.x[0] = x, p.x[1] = y;
      p.v[0] = strip ? 0.5 : -0.5;
      p.v[1] = vy(x, y);
      p.m = m;
      p.u = eos_u(cfg, P, strip ? rho_in : 1.0);
      p.H = support_guess(cfg, 1.0 / n);
      p.id = id++;
      emit(p);
    });
  }
  /// McNally et al. (2012) mode amplitude M (METHODS §6.5).
  static PetscErrorCode mode_amplitude(MPI_Comm comm, const ParticleView &p, double *M) {
    PetscFunctionBeginUser;
    double s[3] = {0, 0, 0};
    for (int i = 0; i < p.n; ++i) {
      const double x = p.x[2 * i], y = p.x[2 * i + 1], vy = p.v[2 * i + 1];
      const double A = p.m[i] / p.rho[i];
      const double E = y < 0.5 ? std::exp(-4 * kPi * std::fabs(y - 0.25)) : std::exp(-4 * kPi * std::fabs((1 - y) - 0.25));
      s[0] += A * vy * std::sin(4 * kPi * x) * E;
      s[1] += A * vy * std::cos(4 * kPi * x) * E;
      s[2] += A * E;
    }
    PetscCall(global_sum(comm, s, 3));
    *M = 2.0 * std::sqrt((s[0] / s[2]) * (s[0] / s[2]) + (s[1] / s[2]) * (s[1] / s[2]));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscErrorCode timeseries(MPI_Comm comm, const Config &, const Box &, const ParticleView &p, double,
                            SeriesRow &row) const override {
    PetscFunctionBeginUser;
    double M = 0;
    PetscCall(mode_amplitude(comm, p, &M));
    row.push_back({"mode_amplitude", M});
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscErrorCode diagnostics(MPI_Comm comm, const Config &, const Box &, const ParticleView &p, double,
                             Json &errors) const override {
    PetscFunctionBeginUser;
    double M = 0;
    PetscCall(mode_amplitude(comm, p, &M));
    errors.set("mode_amplitude", M);
    PetscFunctionReturn(PETSC_SUCCESS);
  }
};

// ---------------------------------------------------------------------------------------------
/// Gresho-Chan vortex (METHODS §6.4) in [0,1]^2 about (1/2, 1/2): a steady rotating flow; every
/// departure of v_phi from the exact profile is numerical. Variant `padded`: the same vortex in a
/// periodic box large enough that no signal (sound at the largest c, plus the kernel support) reaches
/// its boundary before the end time -- the periodic images exert no torque and the total angular
/// momentum is an invariant, as for an isolated vortex (in the unit box it is not: pair forces across
/// the periodic boundary change it once the first sound waves arrive, t ~ 0.03).
class GreshoScene : public Scene {
public:
  const char *name() const override { return "gresho"; }
  bool arranges() const override { return true; }
  const char *description() const override { return "Gresho-Chan vortex, 2-D, steady"; }
  std::vector<std::string> variants() const override { return {"box", "padded"}; }
  bool boosts() const override { return true; }
  /// Side of the box: 1, or for `padded` the smallest integer with 0.4 + 1.25 c_max t_end + 0.1 inside
  /// its half-width (c_max = sqrt(gamma P(r >= 0.4)), the outer, largest pressure).
  static int side(const Config &cfg) {
    if (cfg.scene_variant != "padded") return 1;
    const double cmax = std::sqrt(cfg.gamma * pressure(0.5));
    return static_cast<int>(std::ceil(2.0 * (0.5 + 1.25 * cmax * cfg.t_end)));
  }
  SceneDefaults defaults(const std::string &variant) const override {
    SceneDefaults d;
    d.dim = 2;
    d.resolution = variant == "padded" ? 24 : 128; // padded at t = 1: a 9 x 9 box, 46,656 particles
    d.t_end = 1.0;
    d.diagnostics_interval = 0.05;
    return d;
  }
  PetscErrorCode check(MPI_Comm comm, const Config &cfg) const override {
    PetscFunctionBeginUser;
    PetscCheck(cfg.dim == 2, comm, PETSC_ERR_USER, "-scene gresho is 2-D (-dim 2)");
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  Box box(const Config &cfg) const override {
    Box b;
    const int L = side(cfg);
    for (int a = 0; a < 2; ++a) b.lo[a] = 0.5 - 0.5 * L, b.length[a] = L;
    return b;
  }
  static double vphi(double r) { return r < 0.2 ? 5 * r : r < 0.4 ? 2 - 5 * r : 0.0; }
  static double pressure(double r) {
    return r < 0.2 ? 5 + 12.5 * r * r : r < 0.4 ? 9 + 12.5 * r * r - 20 * r + 4 * std::log(5 * r) : 3 + 4 * std::log(2.0);
  }
  void generate(const Config &cfg, const Box &box, const Emit &emit) const override {
    const int R = cfg.resolution, NL = R * side(cfg);
    const int n[3] = {NL, NL, 1};
    const double dx[3] = {1.0 / R, 1.0 / R, 1.0};
    for_sites(cfg, 2, n, box.lo, dx, [&](int i, int j, int, const double *x) {
      const double X = x[0] - 0.5, Y = x[1] - 0.5, r = std::hypot(X, Y);
      ParticleInit p;
      p.x[0] = x[0], p.x[1] = x[1];
      const double v = vphi(r);
      p.v[0] = r > 0 ? -v * Y / r : 0.0;
      p.v[1] = r > 0 ? v * X / r : 0.0;
      p.m = 1.0 / (static_cast<double>(R) * R);
      p.u = eos_u(cfg, pressure(r), 1.0);
      p.H = support_guess(cfg, 1.0 / R);
      p.id = i + static_cast<std::int64_t>(NL) * j;
      emit(p);
    });
  }
  /// Errors in the vortex's frame: centred on 0.5 + V t (periodic) for -scene_velocity V.
  static PetscErrorCode errors_of(MPI_Comm comm, const Config &cfg, double t, const ParticleView &p, double *l1,
                                  double *l1_binned) {
    PetscFunctionBeginUser;
    constexpr int nb = 50;
    const double L = side(cfg), *V = cfg.scene_velocity;
    const bool moving = V[0] != 0 || V[1] != 0;
    auto offset = [&](double x, int a) {
      if (!moving) return x - 0.5;
      const double d = x - 0.5 - V[a] * t;
      return d - L * std::floor(d / L + 0.5);
    };
    std::vector<double> s(3 * nb + 2, 0.0); // per bin: sum v_phi, sum exact, count; then L1 sums
    for (int i = 0; i < p.n; ++i) {
      const double X = offset(p.x[2 * i], 0), Y = offset(p.x[2 * i + 1], 1), r = std::hypot(X, Y);
      if (!(r < 0.5) || r == 0) continue;
      const double vx = p.v[2 * i] - V[0], vy = p.v[2 * i + 1] - V[1];
      const double vp = (-Y * vx + X * vy) / r, ve = vphi(r);
      const int b = std::min(nb - 1, static_cast<int>(r / 0.5 * nb));
      s[3 * b] += vp, s[3 * b + 1] += ve, s[3 * b + 2] += 1;
      s[3 * nb] += std::fabs(vp - ve), s[3 * nb + 1] += 1;
    }
    PetscCall(global_sum(comm, s.data(), static_cast<int>(s.size())));
    double acc = 0;
    int used = 0;
    for (int b = 0; b < nb; ++b)
      if (s[3 * b + 2] > 0) acc += std::fabs(s[3 * b] - s[3 * b + 1]) / s[3 * b + 2], ++used;
    *l1 = s[3 * nb] / std::max(1.0, s[3 * nb + 1]);
    *l1_binned = used ? acc / used : 0.0;
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscErrorCode timeseries(MPI_Comm comm, const Config &cfg, const Box &, const ParticleView &p, double t,
                            SeriesRow &row) const override {
    PetscFunctionBeginUser;
    double a = 0, b = 0;
    PetscCall(errors_of(comm, cfg, t, p, &a, &b));
    row.push_back({"L1_vphi", a}), row.push_back({"L1_vphi_binned", b});
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscErrorCode diagnostics(MPI_Comm comm, const Config &cfg, const Box &, const ParticleView &p, double t,
                             Json &errors) const override {
    PetscFunctionBeginUser;
    double a = 0, b = 0;
    PetscCall(errors_of(comm, cfg, t, p, &a, &b));
    errors.set("L1_vphi", a);
    errors.set("L1_vphi_binned", b);
    errors.set("bins", 50);
    PetscFunctionReturn(PETSC_SUCCESS);
  }
};

// ---------------------------------------------------------------------------------------------
/// Sedov-Taylor blast (METHODS §6.2): lattice in [0,1]^3 (periodic), rho = 1, background P = 1e-6,
/// E = 1 in the 8 particles nearest the centre. R_s(t) = xi_0 (E t^2 / rho)^(1/5), xi_0 = 1.15167
/// for 3-D and gamma = 5/3.
class SedovScene : public Scene {
public:
  const char *name() const override { return "sedov"; }
  bool arranges() const override { return true; }
  const char *description() const override { return "Sedov-Taylor blast wave, 3-D lattice, E = 1"; }
  std::vector<std::string> parameters() const override { return {"-scene_energy", "-scene_pressure"}; }
  static double energy(const Config &cfg) { return cfg.scene_energy > 0 ? cfg.scene_energy : 1.0; }
  SceneDefaults defaults(const std::string &) const override {
    SceneDefaults d;
    d.dim = 3;
    d.resolution = 64;
    d.t_end = 0.05;
    d.diagnostics_interval = 0.005;
    return d;
  }
  PetscErrorCode check(MPI_Comm comm, const Config &cfg) const override {
    PetscFunctionBeginUser;
    PetscCheck(cfg.dim >= 2, comm, PETSC_ERR_USER, "-scene sedov needs -dim 2 or 3");
    PetscCheck(cfg.resolution % 2 == 0, comm, PETSC_ERR_USER, "-scene_resolution %d: sedov needs an even number",
               cfg.resolution);
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  Box box(const Config &) const override { return Box{}; }
  void generate(const Config &cfg, const Box &box, const Emit &emit) const override {
    const int R = cfg.resolution;
    const int n[3] = {R, R, R};
    const double dx[3] = {1.0 / R, 1.0 / R, 1.0 / R};
    const double m = 1.0 / std::pow(static_cast<double>(R), cfg.dim);
    const int ncentral = 1 << cfg.dim; // the 2^d lattice points around the centre
    const double E = energy(cfg), P0 = cfg.scene_pressure > 0 ? cfg.scene_pressure : 1e-6;
    for_sites(cfg, cfg.dim, n, box.lo, dx, [&](int i, int j, int k, const double *x) {
      ParticleInit p;
      for (int a = 0; a < 3; ++a) p.x[a] = x[a];
      const bool central = (i == R / 2 - 1 || i == R / 2) && (cfg.dim < 2 || j == R / 2 - 1 || j == R / 2) &&
                           (cfg.dim < 3 || k == R / 2 - 1 || k == R / 2);
      p.m = m;
      p.u = central ? E / (ncentral * m) : eos_u(cfg, P0, 1.0);
      p.H = support_guess(cfg, dx[0]);
      p.id = i + static_cast<std::int64_t>(R) * (j + static_cast<std::int64_t>(R) * k);
      emit(p);
    });
  }
  static double shock_radius_exact(const Config &cfg, double t) {
    if (cfg.dim != 3 || std::fabs(cfg.gamma - 5.0 / 3.0) > 1e-9) return -1; // xi_0 only known here
    return 1.15167 * std::pow(energy(cfg) * t * t, 0.2);
  }
  static PetscErrorCode profile(MPI_Comm comm, const Config &cfg, const ParticleView &p, double *r_peak,
                                double *rho_peak) {
    PetscFunctionBeginUser;
    constexpr int nb = 100;
    std::vector<double> s(2 * nb, 0.0);
    for (int i = 0; i < p.n; ++i) {
      double r2 = 0;
      for (int a = 0; a < cfg.dim; ++a) r2 += (p.x[cfg.dim * i + a] - 0.5) * (p.x[cfg.dim * i + a] - 0.5);
      const int b = static_cast<int>(std::sqrt(r2) / 0.5 * nb);
      if (b >= nb) continue;
      s[2 * b] += p.rho[i], s[2 * b + 1] += 1;
    }
    PetscCall(global_sum(comm, s.data(), 2 * nb));
    *rho_peak = 0, *r_peak = 0;
    for (int b = 0; b < nb; ++b)
      if (s[2 * b + 1] > 0 && s[2 * b] / s[2 * b + 1] > *rho_peak)
        *rho_peak = s[2 * b] / s[2 * b + 1], *r_peak = (b + 0.5) * 0.5 / nb;
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscErrorCode timeseries(MPI_Comm comm, const Config &cfg, const Box &, const ParticleView &p, double t,
                            SeriesRow &row) const override {
    PetscFunctionBeginUser;
    double r = 0, rho = 0;
    PetscCall(profile(comm, cfg, p, &r, &rho));
    row.push_back({"shock_radius", r}), row.push_back({"shock_radius_exact", shock_radius_exact(cfg, t)});
    row.push_back({"peak_density", rho});
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscErrorCode diagnostics(MPI_Comm comm, const Config &cfg, const Box &, const ParticleView &p, double t,
                             Json &errors) const override {
    PetscFunctionBeginUser;
    double r = 0, rho = 0;
    PetscCall(profile(comm, cfg, p, &r, &rho));
    const double rs = shock_radius_exact(cfg, t);
    errors.set("shock_radius", r);
    errors.set("shock_radius_exact", rs);
    if (rs > 0) errors.set("shock_radius_rel_error", std::fabs(r - rs) / rs);
    errors.set("peak_density", rho);
    errors.set("bins", 100);
    PetscFunctionReturn(PETSC_SUCCESS);
  }
};

// ---------------------------------------------------------------------------------------------
/// Noh implosion (METHODS §6.3): rho = 1, P = 1e-6, v = -rhat in a periodic box [-1.5, 1.5]^d that
/// keeps the boundary's influence outside r = 0.5 until t = 0.6. Shock at t/3; post-shock density
/// ((gamma+1)/(gamma-1))^d, i.e. 16 in 2-D and 64 in 3-D for gamma = 5/3; pre-shock (1 + t/r)^(d-1).
class NohScene : public Scene {
public:
  const char *name() const override { return "noh"; }
  bool arranges() const override { return true; }
  const char *description() const override { return "Noh implosion, cold gas converging at unit speed"; }
  std::vector<std::string> parameters() const override { return {"-scene_pressure"}; }
  SceneDefaults defaults(const std::string &) const override {
    SceneDefaults d;
    d.dim = 2;
    d.resolution = 64;
    d.t_end = 0.6;
    d.diagnostics_interval = 0.05;
    return d;
  }
  PetscErrorCode check(MPI_Comm comm, const Config &cfg) const override {
    PetscFunctionBeginUser;
    PetscCheck(cfg.dim >= 2, comm, PETSC_ERR_USER, "-scene noh needs -dim 2 or 3");
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  Box box(const Config &) const override {
    Box b;
    for (int a = 0; a < 3; ++a) b.lo[a] = -1.5, b.length[a] = 3.0;
    return b;
  }
  void generate(const Config &cfg, const Box &box, const Emit &emit) const override {
    const int R = cfg.resolution, n1 = 3 * R;
    const int n[3] = {n1, n1, n1};
    const double dx[3] = {1.0 / R, 1.0 / R, 1.0 / R};
    const double m = std::pow(1.0 / R, cfg.dim);
    for_sites(cfg, cfg.dim, n, box.lo, dx, [&](int i, int j, int k, const double *x) {
      double r = 0;
      for (int a = 0; a < cfg.dim; ++a) r += x[a] * x[a];
      r = std::sqrt(r);
      ParticleInit p;
      for (int a = 0; a < 3; ++a) p.x[a] = x[a];
      for (int a = 0; a < cfg.dim; ++a) p.v[a] = r > 0 ? -x[a] / r : 0.0;
      p.m = m;
      p.u = eos_u(cfg, cfg.scene_pressure > 0 ? cfg.scene_pressure : 1e-6, 1.0);
      p.H = support_guess(cfg, dx[0]);
      p.id = i + static_cast<std::int64_t>(n1) * (j + static_cast<std::int64_t>(n1) * k);
      emit(p);
    });
  }
  static PetscErrorCode measure(MPI_Comm comm, const Config &cfg, const ParticleView &p, double t, double *plateau,
                                double *l1, double *penetrating) {
    PetscFunctionBeginUser;
    const double rs = t / 3.0, post = std::pow((cfg.gamma + 1) / (cfg.gamma - 1), cfg.dim);
    double s[5] = {0, 0, 0, 0, 0};
    for (int i = 0; i < p.n; ++i) {
      double r2 = 0, vr = 0;
      for (int a = 0; a < cfg.dim; ++a) r2 += p.x[cfg.dim * i + a] * p.x[cfg.dim * i + a];
      const double r = std::sqrt(r2);
      for (int a = 0; a < cfg.dim; ++a) vr += r > 0 ? p.v[cfg.dim * i + a] * p.x[cfg.dim * i + a] / r : 0.0;
      if (r > 0.25 * rs && r < 0.75 * rs) s[0] += p.rho[i], s[1] += 1; // plateau, away from the centre
      if (r > 0.1 && r < 0.5) {
        const double exact = r < rs ? post : std::pow(1.0 + t / r, cfg.dim - 1);
        s[2] += std::fabs(p.rho[i] - exact), s[3] += 1;
      }
      if (r < 0.75 * rs && vr < -0.5) s[4] += 1; // still falling in behind the shock
    }
    PetscCall(global_sum(comm, s, 5));
    *plateau = s[1] > 0 ? s[0] / s[1] : 0.0;
    *l1 = s[3] > 0 ? s[2] / s[3] : 0.0;
    *penetrating = s[4];
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  /// The shock radius: where the binned mean radial velocity, going outwards from r = rs / 4, first
  /// falls below -1/2 (halfway between the post-shock rest and the unit inflow), interpolated between
  /// bins of width 0.005; -1 if it never does inside r = 0.5.
  static PetscErrorCode shock_radius(MPI_Comm comm, const Config &cfg, const ParticleView &p, double t, double *r_s) {
    PetscFunctionBeginUser;
    constexpr int nb = 100;
    constexpr double width = 0.5 / nb;
    std::vector<double> s(2 * nb, 0.0);
    for (int i = 0; i < p.n; ++i) {
      double r2 = 0, vr = 0;
      for (int a = 0; a < cfg.dim; ++a) r2 += p.x[cfg.dim * i + a] * p.x[cfg.dim * i + a];
      const double r = std::sqrt(r2);
      const int b = static_cast<int>(r / width);
      if (r == 0 || b >= nb) continue;
      for (int a = 0; a < cfg.dim; ++a) vr += p.v[cfg.dim * i + a] * p.x[cfg.dim * i + a] / r;
      s[2 * b] += vr, s[2 * b + 1] += 1;
    }
    PetscCall(global_sum(comm, s.data(), 2 * nb));
    *r_s = -1;
    double prev = 0, r_prev = 0;
    bool have = false;
    for (int b = 0; b < nb; ++b) {
      if (s[2 * b + 1] == 0) continue;
      const double v = s[2 * b] / s[2 * b + 1], r = (b + 0.5) * width;
      if (have && r > 0.25 * t / 3.0 && v < -0.5) {
        *r_s = prev > -0.5 ? r_prev + (r - r_prev) * (prev + 0.5) / (prev - v) : r;
        break;
      }
      prev = v, r_prev = r, have = true;
    }
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscErrorCode timeseries(MPI_Comm comm, const Config &cfg, const Box &, const ParticleView &p, double t,
                            SeriesRow &row) const override {
    PetscFunctionBeginUser;
    double a = 0, b = 0, c = 0;
    PetscCall(measure(comm, cfg, p, t, &a, &b, &c));
    row.push_back({"plateau_density", a}), row.push_back({"L1_density", b}), row.push_back({"penetrating", c});
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscErrorCode diagnostics(MPI_Comm comm, const Config &cfg, const Box &, const ParticleView &p, double t,
                             Json &errors) const override {
    PetscFunctionBeginUser;
    double a = 0, b = 0, c = 0;
    PetscCall(measure(comm, cfg, p, t, &a, &b, &c));
    errors.set("plateau_density", a);
    errors.set("plateau_density_exact", std::pow((cfg.gamma + 1) / (cfg.gamma - 1), cfg.dim));
    errors.set("L1_density", b);
    errors.set("penetrating_particles", c);
    double rs = -1;
    PetscCall(shock_radius(comm, cfg, p, t, &rs));
    errors.set("shock_radius", rs);
    errors.set("shock_radius_exact", t / 3.0);
    if (rs > 0 && t > 0) errors.set("shock_radius_rel_error", std::fabs(rs - t / 3.0) / (t / 3.0));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
};

// ---------------------------------------------------------------------------------------------
/// Sinusoidal shear (METHODS §6.9): v_x = A sin(2 pi y) in [0,1]^2 periodic, rho = 1, c = 1: an
/// exact steady Euler solution. Any decay A(t) = A_0 exp(-nu k^2 t) measures the effective viscosity.
class ShearScene : public Scene {
public:
  const char *name() const override { return "shear"; }
  bool arranges() const override { return true; }
  const char *description() const override { return "sinusoidal shear flow v_x = A sin(2 pi y), 2-D, c = 1"; }
  SceneDefaults defaults(const std::string &) const override {
    SceneDefaults d;
    d.dim = 2;
    d.resolution = 64;
    d.t_end = 2.0;
    d.diagnostics_interval = 0.05;
    return d;
  }
  PetscErrorCode check(MPI_Comm comm, const Config &cfg) const override {
    PetscFunctionBeginUser;
    PetscCheck(cfg.dim >= 2, comm, PETSC_ERR_USER, "-scene shear needs -dim 2 or 3");
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  Box box(const Config &) const override { return Box{}; }
  static double amplitude(const Config &cfg) { return cfg.scene_amplitude > 0 ? cfg.scene_amplitude : 0.1; }
  void generate(const Config &cfg, const Box &box, const Emit &emit) const override {
    const int R = cfg.resolution;
    const int n[3] = {R, R, R};
    const double dx[3] = {1.0 / R, 1.0 / R, 1.0 / R};
    const double A = amplitude(cfg);
    for_sites(cfg, cfg.dim, n, box.lo, dx, [&](int i, int j, int k, const double *x) {
      ParticleInit p;
      for (int a = 0; a < 3; ++a) p.x[a] = x[a];
      p.v[0] = A * std::sin(2 * kPi * x[1]);
      p.m = std::pow(1.0 / R, cfg.dim);
      p.u = eos_u(cfg, 1.0 / cfg.gamma, 1.0);
      p.H = support_guess(cfg, dx[0]);
      p.id = i + static_cast<std::int64_t>(R) * (j + static_cast<std::int64_t>(R) * k);
      emit(p);
    });
  }
  /// Mode amplitude by projection and the velocity noise around the decayed mode.
  static PetscErrorCode measure(MPI_Comm comm, const ParticleView &p, double *Amp, double *noise) {
    PetscFunctionBeginUser;
    const int d = p.dim;
    double s[2] = {0, 0};
    for (int i = 0; i < p.n; ++i) {
      const double A = p.m[i] / p.rho[i], sn = std::sin(2 * kPi * p.x[d * i + 1]);
      s[0] += A * p.v[d * i] * sn, s[1] += A * sn * sn;
    }
    PetscCall(global_sum(comm, s, 2));
    *Amp = s[0] / s[1];
    double q[2] = {0, 0};
    for (int i = 0; i < p.n; ++i) {
      const double ex = *Amp * std::sin(2 * kPi * p.x[d * i + 1]);
      double e2 = (p.v[d * i] - ex) * (p.v[d * i] - ex);
      for (int a = 1; a < d; ++a) e2 += p.v[d * i + a] * p.v[d * i + a];
      q[0] += e2, q[1] += 1;
    }
    PetscCall(global_sum(comm, q, 2));
    *noise = std::sqrt(q[0] / q[1]);
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscErrorCode timeseries(MPI_Comm comm, const Config &, const Box &, const ParticleView &p, double,
                            SeriesRow &row) const override {
    PetscFunctionBeginUser;
    double A = 0, noise = 0;
    PetscCall(measure(comm, p, &A, &noise));
    row.push_back({"mode_amplitude", A}), row.push_back({"velocity_noise", noise});
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscErrorCode diagnostics(MPI_Comm comm, const Config &cfg, const Box &, const ParticleView &p, double t,
                             Json &errors) const override {
    PetscFunctionBeginUser;
    double A = 0, noise = 0;
    PetscCall(measure(comm, p, &A, &noise));
    const double k = 2 * kPi, A0 = amplitude(cfg);
    errors.set("mode_amplitude", A);
    errors.set("velocity_noise", noise);
    // Effective viscosity from the decay (the time-series fit is done by scripts/plot_scene.py too).
    errors.set("nu_eff", t > 0 && A > 0 ? -std::log(A / A0) / (k * k * t) : 0.0);
    PetscFunctionReturn(PETSC_SUCCESS);
  }
};

// ---------------------------------------------------------------------------------------------
/// Agertz et al. (2007) blob test (METHODS §6.6): a cloud of radius 1 and density contrast 10 in
/// pressure equilibrium inside a periodic wind tunnel [0,10] x [0,10] x [0,30], wind at Mach 2.7
/// along z. Equal masses (cloud lattice finer by 10^(1/3)). Cloud mass: rho > 0.64 rho_cl and
/// u < 0.9 u_ext.
class BlobScene : public Scene {
public:
  const char *name() const override { return "blob"; }
  bool arranges() const override { return true; }
  const char *description() const override { return "cloud in a supersonic wind (Agertz et al. 2007), 3-D"; }
  SceneDefaults defaults(const std::string &) const override {
    SceneDefaults d;
    d.dim = 3;
    d.resolution = 4; // background particles per cloud radius: ~2e5 particles
    d.t_end = 4.0 * tau_kh(5.0 / 3.0);
    d.diagnostics_interval = 0.1 * tau_kh(5.0 / 3.0);
    return d;
  }
  static constexpr double kChi = 10, kMach = 2.7, kRadius = 1.0;
  static double wind(double gamma) { return kMach * std::sqrt(gamma * 1.0 / 1.0); }
  static double tau_kh(double gamma) { return 1.6 * 2 * kRadius * std::sqrt(kChi) / wind(gamma); }
  PetscErrorCode check(MPI_Comm comm, const Config &cfg) const override {
    PetscFunctionBeginUser;
    PetscCheck(cfg.dim == 3, comm, PETSC_ERR_USER, "-scene blob is 3-D (-dim 3)");
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  Box box(const Config &) const override {
    Box b;
    b.length[0] = b.length[1] = 10, b.length[2] = 30;
    return b;
  }
  static bool in_cloud(const double *x) {
    const double dx = x[0] - 5, dy = x[1] - 5, dz = x[2] - 5;
    return dx * dx + dy * dy + dz * dz < kRadius * kRadius;
  }
  void generate(const Config &cfg, const Box &, const Emit &emit) const override {
    const int R = cfg.resolution;
    const double de = 1.0 / R, dc = de / std::cbrt(kChi), m = de * de * de; // rho_ext = 1
    const double u_ext = eos_u(cfg, 1.0, 1.0), u_cl = eos_u(cfg, 1.0, kChi);
    std::int64_t id = 0;
    const int nc = static_cast<int>(std::ceil(2 * kRadius / dc));
    for (int k = 0; k < nc; ++k) // the cloud first: ids below the cloud count
      for (int j = 0; j < nc; ++j)
        for (int i = 0; i < nc; ++i) {
          ParticleInit p;
          p.x[0] = 5 - kRadius + (i + 0.5) * dc, p.x[1] = 5 - kRadius + (j + 0.5) * dc;
          p.x[2] = 5 - kRadius + (k + 0.5) * dc;
          if (!in_cloud(p.x)) continue;
          p.m = m, p.u = u_cl, p.H = support_guess(cfg, dc), p.id = id++;
          emit(p);
        }
    const int n[3] = {10 * R, 10 * R, 30 * R};
    const double lo[3] = {0, 0, 0}, dx[3] = {de, de, de};
    const double vw = wind(cfg.gamma);
    for_sites(cfg, 3, n, lo, dx, [&](int, int, int, const double *x) {
      if (in_cloud(x)) return;
      ParticleInit p;
      for (int a = 0; a < 3; ++a) p.x[a] = x[a];
      p.v[2] = vw;
      p.m = m, p.u = u_ext, p.H = support_guess(cfg, de), p.id = id++;
      emit(p);
    });
  }
  static PetscErrorCode cloud_fraction(MPI_Comm comm, const Config &cfg, const ParticleView &p, double *f) {
    PetscFunctionBeginUser;
    const int R = cfg.resolution;
    const double dc = 1.0 / R / std::cbrt(kChi), m = std::pow(1.0 / R, 3);
    long long n0 = 0;
    const int nc = static_cast<int>(std::ceil(2 * kRadius / dc));
    for (int k = 0; k < nc; ++k)
      for (int j = 0; j < nc; ++j)
        for (int i = 0; i < nc; ++i) {
          const double x[3] = {5 - kRadius + (i + 0.5) * dc, 5 - kRadius + (j + 0.5) * dc, 5 - kRadius + (k + 0.5) * dc};
          n0 += in_cloud(x);
        }
    const double u_ext = eos_u(cfg, 1.0, 1.0);
    double s = 0;
    for (int i = 0; i < p.n; ++i)
      if (p.rho[i] > 0.64 * kChi && p.u[i] < 0.9 * u_ext) s += p.m[i];
    PetscCall(global_sum(comm, &s, 1));
    *f = s / (m * static_cast<double>(n0));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscErrorCode timeseries(MPI_Comm comm, const Config &cfg, const Box &, const ParticleView &p, double t,
                            SeriesRow &row) const override {
    PetscFunctionBeginUser;
    double f = 0;
    PetscCall(cloud_fraction(comm, cfg, p, &f));
    row.push_back({"t_over_tau_kh", t / tau_kh(cfg.gamma)}), row.push_back({"cloud_mass_fraction", f});
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscErrorCode diagnostics(MPI_Comm comm, const Config &cfg, const Box &, const ParticleView &p, double t,
                             Json &errors) const override {
    PetscFunctionBeginUser;
    double f = 0;
    PetscCall(cloud_fraction(comm, cfg, p, &f));
    errors.set("cloud_mass_fraction", f);
    errors.set("t_over_tau_kh", t / tau_kh(cfg.gamma));
    errors.set("tau_kh", tau_kh(cfg.gamma));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
};

// ---------------------------------------------------------------------------------------------
/// Stationary contact discontinuity (METHODS §6.8a): periodic [0,1]^2 with a stripe of density 4
/// in 0.25 < x < 0.75 (equal masses, inner spacing halved), P = 2.5, v = 0, for 5 sound crossings.
/// -scene_contrast C sets the density ratio (variant "spacing": inner lattice round(sqrt(C) R) per
/// unit length, its density what that gives; "mass": one lattice, masses in the ratio C), and
/// -scene_pressure P the pressure; -scene_velocity moves it (a cold stream in a hot medium).
class ContactScene : public Scene {
public:
  const char *name() const override { return "contact"; }
  bool arranges() const override { return true; }
  const char *description() const override { return "stationary density jump (rho 4 | 1) at uniform pressure"; }
  std::vector<std::string> variants() const override { return {"spacing", "mass"}; }
  std::vector<std::string> parameters() const override { return {"-scene_contrast", "-scene_pressure"}; }
  bool boosts() const override { return true; }
  static double pressure(const Config &cfg) { return cfg.scene_pressure > 0 ? cfg.scene_pressure : 2.5; }
  SceneDefaults defaults(const std::string &) const override {
    SceneDefaults d;
    d.dim = 2;
    d.resolution = 64;
    d.t_end = 5.0 / std::sqrt(5.0 / 3.0 * 2.5); // 5 crossings of the unit box at the outer sound speed
    d.diagnostics_interval = d.t_end / 50;
    return d;
  }
  PetscErrorCode check(MPI_Comm comm, const Config &cfg) const override {
    PetscFunctionBeginUser;
    PetscCheck(cfg.dim == 2, comm, PETSC_ERR_USER, "-scene contact is 2-D (-dim 2)");
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  Box box(const Config &) const override { return Box{}; }
  void generate(const Config &cfg, const Box &, const Emit &emit) const override {
    const int R = cfg.resolution;
    std::int64_t id = 0;
    const double m = 1.0 / (static_cast<double>(R) * R);
    int nd = 0;
    double rho_d = 0;
    dense_lattice(cfg, cfg.scene_variant != "mass", &nd, &rho_d);
    const Arrangement &arr = Arrangement::of(cfg);
    for (int pass = 0; pass < 2; ++pass) {
      const int n = pass ? R : nd;
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          double d[3];
          site_offset(arr, i, j, n, n, d);
          const double x = (i + 0.5 + d[0]) / n, y = (j + 0.5 + d[1]) / n;
          const bool in = x > 0.25 && x < 0.75;
          if (in != (pass == 0)) continue;
          ParticleInit p;
          p.x[0] = x, p.x[1] = y;
          p.m = in && cfg.scene_variant == "mass" ? rho_d * m : m;
          p.u = eos_u(cfg, pressure(cfg), in ? rho_d : 1.0);
          p.H = support_guess(cfg, 1.0 / n);
          p.id = id++;
          emit(p);
        }
    }
  }
  /// Largest and mean |P - P0| / P0, and the largest speed in the frame of -scene_velocity.
  static PetscErrorCode measure(MPI_Comm comm, const Config &cfg, const ParticleView &p, double *blip,
                                double *mean_dP, double *vmax) {
    PetscFunctionBeginUser;
    const double P0 = pressure(cfg);
    double mx[2] = {0, 0}, s[2] = {0, 0};
    for (int i = 0; i < p.n; ++i) {
      const double d = std::fabs(p.P[i] - P0) / P0;
      mx[0] = std::max(mx[0], d), s[0] += d, s[1] += 1;
      mx[1] = std::max(mx[1], std::hypot(p.v[2 * i] - cfg.scene_velocity[0], p.v[2 * i + 1] - cfg.scene_velocity[1]));
    }
    PetscCall(global_max(comm, mx, 2));
    PetscCall(global_sum(comm, s, 2));
    *blip = mx[0], *mean_dP = s[0] / s[1], *vmax = mx[1];
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscErrorCode timeseries(MPI_Comm comm, const Config &cfg, const Box &, const ParticleView &p, double,
                            SeriesRow &row) const override {
    PetscFunctionBeginUser;
    double b = 0, m = 0, v = 0;
    PetscCall(measure(comm, cfg, p, &b, &m, &v));
    row.push_back({"max_dP_over_P", b}), row.push_back({"mean_dP_over_P", m}), row.push_back({"max_speed", v});
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscErrorCode diagnostics(MPI_Comm comm, const Config &cfg, const Box &, const ParticleView &p, double,
                             Json &errors) const override {
    PetscFunctionBeginUser;
    double b = 0, m = 0, v = 0;
    PetscCall(measure(comm, cfg, p, &b, &m, &v));
    errors.set("max_dP_over_P", b);
    errors.set("mean_dP_over_P", m);
    errors.set("max_speed", v);
    PetscFunctionReturn(PETSC_SUCCESS);
  }
};

} // namespace

std::unique_ptr<Scene> make_square_scene() { return std::unique_ptr<Scene>(new SquareScene); }
std::unique_ptr<Scene> make_kh_scene() { return std::unique_ptr<Scene>(new KelvinHelmholtzScene); }
std::unique_ptr<Scene> make_gresho_scene() { return std::unique_ptr<Scene>(new GreshoScene); }
std::unique_ptr<Scene> make_sedov_scene() { return std::unique_ptr<Scene>(new SedovScene); }
std::unique_ptr<Scene> make_noh_scene() { return std::unique_ptr<Scene>(new NohScene); }
std::unique_ptr<Scene> make_shear_scene() { return std::unique_ptr<Scene>(new ShearScene); }
std::unique_ptr<Scene> make_blob_scene() { return std::unique_ptr<Scene>(new BlobScene); }
std::unique_ptr<Scene> make_contact_scene() { return std::unique_ptr<Scene>(new ContactScene); }

} // namespace sph
