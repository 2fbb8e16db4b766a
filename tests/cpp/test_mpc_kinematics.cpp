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

// psi_{k+1} of one closed-form trailer step from (x_k, psi_k) to x_{k+1}
double trailer_step(const double* a, const double* b, double psi, double offset, double length) {
  const double pair[6] = {a[0], a[1], a[2], b[0], b[1], b[2]};
  double out[2];
  trailer_headings(pair, 2, psi, offset, length, out);
  return out[1];
}

TEST(MpcKinematics, TrailerRowsAreTheCentralDifferencesOfTheStep) {
  // pulled, pushed (psi - alpha near pi, where the trailer is unstable) and sideways steps
  const double offset = 0.3;
  const double length = 0.6;
  const double states[12] = {0.0, 0.0, 0.2, 0.05, 0.01, 0.3, 0.02, 0.0, 0.1, 0.02, -0.04, 0.15};
  const double headings_in[4] = {0.5, 0.0, 0.0, 0.0};
  double headings[4];
  trailer_headings(states, 4, headings_in[0], offset, length, headings);
  double next[9];
  double prev[8];
  double rhs[3];
  trailer_rows(states, headings, 3, offset, length, next, prev, rhs);
  const double eps = 1e-6;
  // d psi_{k+1} / d (component c of the state at `which` = k or k + 1), centrally
  auto derivative = [&](int k, int which, int c) {
    double up[6];
    double down[6];
    for (int i = 0; i < 6; ++i) {
      up[i] = down[i] = states[3 * k + i];
    }
    up[3 * (which - k) + c] += eps;
    down[3 * (which - k) + c] -= eps;
    return (trailer_step(up, up + 3, headings[k], offset, length) -
            trailer_step(down, down + 3, headings[k], offset, length)) /
           (2 * eps);
  };
  for (int k = 0; k < 3; ++k) {
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(next[3 * k + c], -derivative(k, k + 1, c), 1e-7) << "k " << k << " c " << c;
      if (k > 0) {
        EXPECT_NEAR(prev[4 * (k - 1) + c], -derivative(k, k, c), 1e-7) << "k " << k << " c " << c;
      }
    }
    if (k > 0) {
      const double* a = states + 3 * k;
      const double by_heading = (trailer_step(a, a + 3, headings[k] + eps, offset, length) -
                                 trailer_step(a, a + 3, headings[k] - eps, offset, length)) /
                                (2 * eps);
      EXPECT_NEAR(prev[4 * (k - 1) + 3], -by_heading, 1e-7);
    }
  }
  // at the nominal point the rows read psi_{k+1} exactly
  EXPECT_NEAR(rhs[0], headings[1] + next[0] * states[3] + next[1] * states[4] + next[2] * states[5],
              1e-14);
}

TEST(MpcKinematics, TrailerRowsWithoutTravelAreTheirLimit) {
  // a hinge that does not move (the robot turning about it): d psi = -(e_psi x d hinge) / L
  const double offset = 0.0;
  const double length = 0.6;
  const double states[6] = {1.0, 2.0, 0.4, 1.0, 2.0, 0.9};
  const double headings[2] = {0.7, 0.7};
  double next[3];
  double rhs[1];
  trailer_rows(states, headings, 1, offset, length, next, nullptr, rhs);
  EXPECT_NEAR(next[0], std::sin(0.7) / length, 1e-12);
  EXPECT_NEAR(next[1], -std::cos(0.7) / length, 1e-12);
  EXPECT_NEAR(next[2], 0.0, 1e-12);
  EXPECT_TRUE(std::isfinite(rhs[0]));
}

}  // namespace
}  // namespace hexguide
