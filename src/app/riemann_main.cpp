// sph_riemann: prints the exact Riemann solution (the same solver the Sod scene uses) as columns
// "x rho v P u" for plots and scripts.
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "sph/riemann.hpp"

int main(int argc, char **argv) {
  double g = 5.0 / 3.0, t = 0.2, x0 = 1.0, xmin = 0.0, xmax = 2.0;
  double rl = 1.0, vl = 0.0, pl = 1.0, rr = 0.125, vr = 0.0, pr = 0.1;
  int n = 1000;
  for (int i = 1; i + 1 < argc; i += 2) {
    const char *k = argv[i];
    const double v = std::atof(argv[i + 1]);
    if (!std::strcmp(k, "--gamma")) g = v;
    else if (!std::strcmp(k, "--t")) t = v;
    else if (!std::strcmp(k, "--x0")) x0 = v;
    else if (!std::strcmp(k, "--xmin")) xmin = v;
    else if (!std::strcmp(k, "--xmax")) xmax = v;
    else if (!std::strcmp(k, "--n")) n = static_cast<int>(v);
    else if (!std::strcmp(k, "--left")) {
      if (i + 3 >= argc) return 2;
      rl = std::atof(argv[i + 1]), vl = std::atof(argv[i + 2]), pl = std::atof(argv[i + 3]);
      i += 2;
    } else if (!std::strcmp(k, "--right")) {
      if (i + 3 >= argc) return 2;
      rr = std::atof(argv[i + 1]), vr = std::atof(argv[i + 2]), pr = std::atof(argv[i + 3]);
      i += 2;
    } else {
      std::fprintf(stderr, "sph_riemann: unknown argument %s\n", k);
      return 2;
    }
  }
  const sph::ExactRiemann r({rl, vl, pl}, {rr, vr, pr}, g);
  for (int i = 0; i < n; ++i) {
    const double x = xmin + (xmax - xmin) * (i + 0.5) / n;
    const sph::PrimitiveState s = t > 0 ? r.sample((x - x0) / t) : (x < x0 ? sph::PrimitiveState{rl, vl, pl}
                                                                          : sph::PrimitiveState{rr, vr, pr});
    std::printf("%.10g %.10g %.10g %.10g %.10g\n", x, s.rho, s.v, s.P, s.P / ((g - 1) * s.rho));
  }
  return 0;
}
