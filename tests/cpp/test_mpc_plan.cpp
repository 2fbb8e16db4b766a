#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "hexguide/mpc_plan.hpp"

namespace hexguide {
namespace {

const double kIdentity[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
const double kZero[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};

TEST(MpcPlan, StraightAtACircleGivesTheDistanceConditions) {
  // 0.5 m/s along +x towards a circle of radius 0.5 at x = 3: h_k = 3 - 0.05 k - 0.5 - d_safe
  const std::size_t z = 4;
  const double dt = 0.1;
  std::vector<double> inputs(3 * z, 0.0);
  for (std::size_t k = 0; k < z; ++k) {
    inputs[3 * k] = 0.5;
  }
  std::vector<double> ellipses;
  for (std::size_t k = 0; k <= z; ++k) {
    ellipses.insert(ellipses.end(), {3.0, 0.0, 0.5, 0.5, 0.0});
  }
  PlanBarriers barriers;
  barriers.agents = 1;
  barriers.d_safe_robot = 0.3;
  barriers.beta = 0.2;
  PlanWeights weights{kZero, kZero, kZero, kZero};
  const double state[3] = {0.0, 0.0, 0.0};
  const double mu_pow[4] = {1, 1, 1, 1};
  const double zeros[3] = {0, 0, 0};
  std::vector<double> reference(3 * (z + 1), 0.0);
  std::vector<double> states(3 * (z + 1));
  std::vector<double> h(z + 1);
  std::vector<double> conditions(z);
  std::vector<double> shortfall(2 * z);
  std::vector<double> headings(z + 1);
  const double cost = evaluate_plan(state, inputs.data(), z, dt, ellipses.data(), 1, barriers,
                                    weights, mu_pow, zeros, reference.data(), zeros, states.data(),
                                    h.data(), conditions.data(), shortfall.data(), headings.data());
  EXPECT_EQ(cost, 0.0);
  for (std::size_t k = 0; k <= z; ++k) {
    EXPECT_NEAR(h[k], 2.2 - 0.05 * static_cast<double>(k), 1e-12);
  }
  for (std::size_t k = 0; k < z; ++k) {
    // h_{k+1} - 0.8 h_k = 0.2 h_k - 0.05 > 0: no shortfall
    EXPECT_NEAR(conditions[k], h[k + 1] - 0.8 * h[k], 1e-12);
    EXPECT_EQ(shortfall[k], 0.0);
    EXPECT_EQ(shortfall[z + k], 0.0);
  }
}

TEST(MpcPlan, ShortfallIsTheWorstObstaclesConditionBelowZero) {
  // the robot rests while a circle runs into it: the condition falls below zero, by exactly
  // -(h_{k+1} - (1 - beta) h_k), and the faster of two such circles sets the shortfall
  const std::size_t z = 2;
  std::vector<double> inputs(3 * z, 0.0);
  std::vector<double> ellipses;
  for (double speed : {0.3, 0.6}) {
    for (std::size_t k = 0; k <= z; ++k) {
      ellipses.insert(ellipses.end(), {2.0 - speed * static_cast<double>(k), 0.0, 1.0, 1.0, 0.0});
    }
  }
  PlanBarriers barriers;
  barriers.agents = 1;
  barriers.beta = 0.5;
  PlanWeights weights{kZero, kZero, kZero, kZero};
  const double state[3] = {0.0, 0.0, 0.0};
  const double mu_pow[2] = {1, 1};
  const double zeros[3] = {0, 0, 0};
  std::vector<double> reference(3 * (z + 1), 0.0);
  std::vector<double> states(3 * (z + 1));
  std::vector<double> h(2 * (z + 1));
  std::vector<double> conditions(2 * z);
  std::vector<double> shortfall(2 * z);
  std::vector<double> headings(z + 1);
  evaluate_plan(state, inputs.data(), z, 0.1, ellipses.data(), 2, barriers, weights, mu_pow, zeros,
                reference.data(), zeros, states.data(), h.data(), conditions.data(),
                shortfall.data(), headings.data());
  // fast circle: h = 1, 0.4, -0.2; conditions 0.4 - 0.5 = -0.1, -0.2 - 0.2 = -0.4
  EXPECT_NEAR(h[z + 1 + 1], 0.4, 1e-12);
  EXPECT_NEAR(shortfall[0], 0.1, 1e-12);
  EXPECT_NEAR(shortfall[1], 0.4, 1e-12);
}

TEST(MpcPlan, TrackingCostWrapsTheHeadingAndWeighsEachTerm) {
  const std::size_t z = 2;
  const double dt = 0.5;
  // one step turning at 1 rad/s, then resting
  const double inputs[6] = {0.0, 0.0, 1.0, 0.0, 0.0, 0.0};
  const double state[3] = {0.0, 0.0, 3.0};
  // reference heading -2.783 + 2 pi = 3.5 is where the robot ends: wrapped, no error
  const double reference[9] = {0, 0, 0, 0, 0, 3.5 - 2 * M_PI, 0, 0, 3.5 - 2 * M_PI};
  const double mu_pow[2] = {1.0, 0.5};
  const double v_tgt[3] = {0.0, 0.0, 2.0};
  const double u_prev[3] = {0.0, 0.0, 0.0};
  const double s_weight[9] = {0, 0, 0, 0, 0, 0, 0, 0, 3};
  PlanWeights weights{kIdentity, kIdentity, kIdentity, s_weight};
  PlanBarriers barriers;
  std::vector<double> states(3 * (z + 1));
  std::vector<double> shortfall(2 * z);
  std::vector<double> headings(z + 1);
  const double cost =
      evaluate_plan(state, inputs, z, dt, nullptr, 0, barriers, weights, mu_pow, v_tgt, reference,
                    u_prev, states.data(), nullptr, nullptr, shortfall.data(), headings.data());
  // force compliance: (1 - 2)^2 + (0 - 1)^2; smoothness 3 (1^2 + 1^2)
  EXPECT_NEAR(cost, 2.0 + 6.0, 1e-12);
}

TEST(MpcPlan, TrailerUserBehindTheHingeAndItsCaneBound) {
  // the robot turns in place at 1 rad/s with the hinge on its centre: the trailer's user stays
  // where it is, so the cane angle grows by 0.1 rad a step from 0.5; past the 0.65 rad bound it
  // joins the user's shortfall, with no obstacle at all
  const std::size_t z = 3;
  std::vector<double> inputs;
  for (std::size_t k = 0; k < z; ++k) {
    inputs.insert(inputs.end(), {0.0, 0.0, 1.0});
  }
  PlanBarriers barriers;
  barriers.agents = 2;
  barriers.beta = 0.5;
  barriers.trailer = true;
  barriers.hinge_offset = 0.0;
  barriers.cane_length = 0.9;
  barriers.cane_angle = -0.5;
  barriers.cane_bound = 0.65;
  PlanWeights weights{kZero, kZero, kZero, kZero};
  const double state[3] = {0.0, 0.0, 0.0};
  const double mu_pow[3] = {1, 1, 1};
  const double zeros[3] = {0, 0, 0};
  std::vector<double> reference(3 * (z + 1), 0.0);
  std::vector<double> states(3 * (z + 1));
  std::vector<double> shortfall(2 * z);
  std::vector<double> headings(z + 1);
  evaluate_plan(state, inputs.data(), z, 0.1, nullptr, 0, barriers, weights, mu_pow, zeros,
                reference.data(), zeros, states.data(), nullptr, nullptr, shortfall.data(),
                headings.data());
  for (std::size_t k = 0; k <= z; ++k) {
    EXPECT_NEAR(headings[k], -0.5, 1e-12);
  }
  EXPECT_NEAR(shortfall[z + 0], 0.0, 1e-12);
  EXPECT_NEAR(shortfall[z + 1], 0.05, 1e-12);
  EXPECT_NEAR(shortfall[z + 2], 0.15, 1e-12);
  EXPECT_EQ(shortfall[0], 0.0);
}

TEST(MpcPlan, LimitsClipToTheBoundsThenStepByStep) {
  const double bounds[3] = {0.5, 0.5, 1.0};
  const double inf = std::numeric_limits<double>::infinity();
  const double step[3] = {0.1, 0.1, inf};
  const double u_prev[3] = {0.45, -0.5, 0.0};
  double inputs[9] = {2.0, 0.0, 3.0, 0.2, 0.0, -3.0, 0.5, 0.0, 0.2};
  PlanLimits limits{bounds, step};
  limit_inputs(inputs, 3, u_prev, limits);
  EXPECT_NEAR(inputs[0], 0.5, 1e-15);   // bound, within one step of 0.45
  EXPECT_NEAR(inputs[3], 0.4, 1e-15);   // one step down from 0.5
  EXPECT_NEAR(inputs[6], 0.5, 1e-15);   // one step up again
  EXPECT_NEAR(inputs[1], -0.4, 1e-15);  // one step from -0.5 towards 0
  EXPECT_EQ(inputs[2], 1.0);            // no step limit on the yaw rate
  EXPECT_EQ(inputs[5], -1.0);
  PlanLimits bounds_only{bounds, nullptr};
  double more[3] = {-2.0, 0.3, 0.0};
  limit_inputs(more, 1, u_prev, bounds_only);
  EXPECT_EQ(more[0], -0.5);
  EXPECT_EQ(more[1], 0.3);
}

}  // namespace
}  // namespace hexguide
