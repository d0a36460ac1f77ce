// The exact Riemann solver against the values of METHODS §6.1 (checked there with an independent
// solver), and the structure of the solution.
#include <gtest/gtest.h>

#include <cmath>

#include "sph/riemann.hpp"

using namespace sph;

TEST(Riemann, SodGamma14) {
  ExactRiemann r({1.0, 0.0, 1.0}, {0.125, 0.0, 0.1}, 1.4);
  EXPECT_NEAR(r.p_star(), 0.30313, 1e-5);
  EXPECT_NEAR(r.v_star(), 0.92745, 1e-5);
  EXPECT_NEAR(r.rho_star_left(), 0.42632, 1e-5);
  EXPECT_NEAR(r.rho_star_right(), 0.26557, 1e-5);
  EXPECT_NEAR(r.right_wave_speed(), 1.75216, 1e-5);
  EXPECT_NEAR(r.left_wave_speed(), -1.18322, 1e-5);
}

TEST(Riemann, SodGamma53) {
  ExactRiemann r({1.0, 0.0, 1.0}, {0.125, 0.0, 0.1}, 5.0 / 3.0);
  EXPECT_NEAR(r.p_star(), 0.29395, 1e-5);
  EXPECT_NEAR(r.v_star(), 0.84119, 1e-5);
  EXPECT_NEAR(r.rho_star_left(), 0.47969, 1e-5);
  EXPECT_NEAR(r.rho_star_right(), 0.22981, 1e-5);
  EXPECT_NEAR(r.right_wave_speed(), 1.84447, 1e-5);
  // Samples: undisturbed states outside the fan, continuity through the rarefaction.
  EXPECT_DOUBLE_EQ(r.sample(-2.0).rho, 1.0);
  EXPECT_DOUBLE_EQ(r.sample(2.0).rho, 0.125);
  EXPECT_NEAR(r.sample(-std::sqrt(5.0 / 3.0) + 1e-9).rho, 1.0, 1e-6);
  EXPECT_NEAR(r.sample(-0.16940 - 1e-9).rho, r.rho_star_left(), 1e-4);
  EXPECT_NEAR(r.sample(0.5).P, r.p_star(), 1e-12);
  EXPECT_NEAR(r.sample(1.0).rho, r.rho_star_right(), 1e-12);
}
