#include "sph/riemann.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace sph {

ExactRiemann::ExactRiemann(PrimitiveState left, PrimitiveState right, double gamma)
    : L_(left), R_(right), g_(gamma) {
  cL_ = std::sqrt(g_ * L_.P / L_.rho);
  cR_ = std::sqrt(g_ * R_.P / R_.rho);
  const double dv = R_.v - L_.v;
  if (2.0 * (cL_ + cR_) / (g_ - 1.0) <= dv) throw std::runtime_error("Riemann problem creates vacuum");
  // Two-rarefaction initial guess (Toro eq. 4.46), then Newton on f_L + f_R + dv = 0 (eq. 4.5).
  const double z = (g_ - 1.0) / (2.0 * g_);
  double p = std::pow((cL_ + cR_ - 0.5 * (g_ - 1.0) * dv) /
                          (cL_ / std::pow(L_.P, z) + cR_ / std::pow(R_.P, z)),
                      1.0 / z);
  p = std::max(p, 1e-12 * std::min(L_.P, R_.P));
  for (int it = 0; it < 100; ++it) {
    double dfl, dfr;
    const double f = pressure_function(p, L_, cL_, &dfl) + pressure_function(p, R_, cR_, &dfr) + dv;
    double pn = p - f / (dfl + dfr);
    if (pn <= 0) pn = 0.1 * p;
    const double change = 2.0 * std::fabs(pn - p) / (pn + p);
    p = pn;
    if (change < 1e-15) break;
  }
  p_star_ = p;
  double d1, d2;
  v_star_ = 0.5 * (L_.v + R_.v) + 0.5 * (pressure_function(p, R_, cR_, &d1) - pressure_function(p, L_, cL_, &d2));
}

double ExactRiemann::pressure_function(double p, const PrimitiveState &s, double c, double *df) const {
  if (p > s.P) { // shock (Toro eq. 4.6, 4.37)
    const double A = 2.0 / ((g_ + 1.0) * s.rho), B = (g_ - 1.0) / (g_ + 1.0) * s.P;
    const double q = std::sqrt(A / (p + B));
    *df = q * (1.0 - 0.5 * (p - s.P) / (p + B));
    return (p - s.P) * q;
  }
  const double pr = p / s.P; // rarefaction (Toro eq. 4.7)
  *df = 1.0 / (s.rho * c) * std::pow(pr, -(g_ + 1.0) / (2.0 * g_));
  return 2.0 * c / (g_ - 1.0) * (std::pow(pr, (g_ - 1.0) / (2.0 * g_)) - 1.0);
}

double ExactRiemann::rho_star_left() const {
  const double pr = p_star_ / L_.P, gr = (g_ - 1.0) / (g_ + 1.0);
  if (p_star_ > L_.P) return L_.rho * (pr + gr) / (gr * pr + 1.0);
  return L_.rho * std::pow(pr, 1.0 / g_);
}

double ExactRiemann::rho_star_right() const {
  const double pr = p_star_ / R_.P, gr = (g_ - 1.0) / (g_ + 1.0);
  if (p_star_ > R_.P) return R_.rho * (pr + gr) / (gr * pr + 1.0);
  return R_.rho * std::pow(pr, 1.0 / g_);
}

double ExactRiemann::right_wave_speed() const {
  if (p_star_ > R_.P)
    return R_.v + cR_ * std::sqrt((g_ + 1.0) / (2.0 * g_) * p_star_ / R_.P + (g_ - 1.0) / (2.0 * g_));
  return R_.v + cR_;
}

double ExactRiemann::left_wave_speed() const {
  if (p_star_ > L_.P)
    return L_.v - cL_ * std::sqrt((g_ + 1.0) / (2.0 * g_) * p_star_ / L_.P + (g_ - 1.0) / (2.0 * g_));
  return L_.v - cL_;
}

PrimitiveState ExactRiemann::sample(double xi) const {
  const double g = g_;
  if (xi <= v_star_) { // left of the contact
    if (p_star_ > L_.P) {
      return xi < left_wave_speed() ? L_ : PrimitiveState{rho_star_left(), v_star_, p_star_};
    }
    const double head = L_.v - cL_;
    const double cstar = cL_ * std::pow(p_star_ / L_.P, (g - 1.0) / (2.0 * g));
    const double tail = v_star_ - cstar;
    if (xi <= head) return L_;
    if (xi >= tail) return {rho_star_left(), v_star_, p_star_};
    const double f = 2.0 / (g + 1.0) + (g - 1.0) / ((g + 1.0) * cL_) * (L_.v - xi);
    return {L_.rho * std::pow(f, 2.0 / (g - 1.0)), 2.0 / (g + 1.0) * (cL_ + 0.5 * (g - 1.0) * L_.v + xi),
            L_.P * std::pow(f, 2.0 * g / (g - 1.0))};
  }
  if (p_star_ > R_.P) {
    return xi > right_wave_speed() ? R_ : PrimitiveState{rho_star_right(), v_star_, p_star_};
  }
  const double head = R_.v + cR_;
  const double cstar = cR_ * std::pow(p_star_ / R_.P, (g - 1.0) / (2.0 * g));
  const double tail = v_star_ + cstar;
  if (xi >= head) return R_;
  if (xi <= tail) return {rho_star_right(), v_star_, p_star_};
  const double f = 2.0 / (g + 1.0) - (g - 1.0) / ((g + 1.0) * cR_) * (R_.v - xi);
  return {R_.rho * std::pow(f, 2.0 / (g - 1.0)), 2.0 / (g + 1.0) * (-cR_ + 0.5 * (g - 1.0) * R_.v + xi),
          R_.P * std::pow(f, 2.0 * g / (g - 1.0))};
}

} // namespace sph
