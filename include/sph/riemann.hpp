#pragma once
// Exact solution of the Riemann problem for an ideal gas (Toro, "Riemann Solvers and Numerical
// Methods for Fluid Dynamics", ch. 4): used by the Sod scene's error norms, tests and plots.

namespace sph {

struct PrimitiveState {
  double rho, v, P;
};

class ExactRiemann {
public:
  ExactRiemann(PrimitiveState left, PrimitiveState right, double gamma);
  /// State at similarity coordinate xi = (x - x0) / t.
  PrimitiveState sample(double xi) const;
  double p_star() const { return p_star_; }
  double v_star() const { return v_star_; }
  double rho_star_left() const;
  double rho_star_right() const;
  /// Speed of the right-moving wave front (shock or rarefaction head).
  double right_wave_speed() const;
  double left_wave_speed() const;

private:
  double pressure_function(double p, const PrimitiveState &s, double c, double *derivative) const;
  PrimitiveState L_, R_;
  double g_, cL_, cR_, p_star_, v_star_;
};

} // namespace sph
