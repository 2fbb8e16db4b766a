#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "hexguide/mpc_kinematics.hpp"

namespace hexguide {
namespace {

TEST(MpcKinematics, QuarterTurnThenStraight) {
  // turn in place by pi/2 over 5 steps, then 1 m/s forward (body x) for 2 steps: moves along +y
  const double dt = 0.1;
  const double w = (M_PI / 2) / (5 * dt);
  std::vector<double> inputs;
  for (int k = 0; k < 5; ++k) {
    inputs.insert(inputs.end(), {0.0, 0.0, w});
  }
  inputs.insert(inputs.end(), {1.0, 0.0, 0.0, 1.0, 0.0, 0.0});
  std::vector<double> out(3 * 8);
  const double start[3] = {1.0, -2.0, 0.0};
  rollout(start, inputs.data(), 7, dt, out.data());
  EXPECT_EQ(out[0], 1.0);
  EXPECT_NEAR(out[3 * 5 + 2], M_PI / 2, 1e-12);
  EXPECT_NEAR(out[3 * 5 + 0], 1.0, 1e-12);
  EXPECT_NEAR(out[3 * 7 + 0], 1.0, 1e-12);
  EXPECT_NEAR(out[3 * 7 + 1], -2.0 + 0.2, 1e-12);
}

TEST(MpcKinematics, TrailerFollowsATractrixBehindASidewaysHinge) {
  // the hinge (on the centre) moves 0.3 m sideways, across a straight cane of length 0.6: the
  // tractrix tan(beta / 2) = tan(beta_0 / 2) exp(-travel / L), beta the angle from the direction
  // of travel, beta_0 = -pi/2
  const double states[6] = {0.0, 0.0, 0.0, 0.0, 0.3, 0.0};
  double psi[2];
  trailer_headings(states, 2, 0.0, 0.0, 0.6, psi);
  EXPECT_EQ(psi[0], 0.0);
  const double beta = 2.0 * std::atan(-std::exp(-0.5));
  EXPECT_NEAR(psi[1], M_PI / 2 + beta, 1e-12);
}

TEST(MpcKinematics, TrailerHoldsAStraightCaneWhenBackingUp) {
  const double states[9] = {0.0, 0.0, 0.0, -0.1, 0.0, 0.0, -0.2, 0.0, 0.0};
  double psi[3];
  trailer_headings(states, 3, 0.0, 0.3, 0.6, psi);
  EXPECT_NEAR(psi[1], 0.0, 1e-12);
  EXPECT_NEAR(psi[2], 0.0, 1e-12);
}

TEST(MpcKinematics, SidewaysInputMovesAlongTheLeftOfTheHeading) {
  const double start[3] = {0.0, 0.0, 0.3};
  const double inputs[3] = {0.0, 0.5, 0.0};
  double out[6];
  rollout(start, inputs, 1, 0.2, out);
  EXPECT_NEAR(out[3], -0.1 * std::sin(0.3), 1e-15);
  EXPECT_NEAR(out[4], 0.1 * std::cos(0.3), 1e-15);
  EXPECT_EQ(out[5], 0.3);
}

}  // namespace
}  // namespace hexguide
