#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "hexguide/mpc_cbf.hpp"

namespace hexguide {
namespace {

double eval(const std::vector<double>& state, const std::vector<double>& ellipse, double d_safe,
            const CbfPoint& point, double* grad) {
  double h = 0.0;
  ellipse_cbf(state.data(), 1, ellipse.data(), 1, d_safe, point, &h, grad);
  return h;
}

TEST(MpcCbf, CircleIsDistanceMinusRadius) {
  double grad[3];
  const double h = eval({3.0, 4.0, 0.2}, {0.0, 0.0, 1.5, 1.5, 0.3}, 0.5, CbfPoint{}, grad);
  EXPECT_NEAR(h, 5.0 - 1.5 - 0.5, 1e-12);
  EXPECT_NEAR(grad[0], 0.6, 1e-12);
  EXPECT_NEAR(grad[1], 0.8, 1e-12);
  EXPECT_EQ(grad[2], 0.0);
}

TEST(MpcCbf, EllipseAxesAndUserBehind) {
  double grad[3];
  EXPECT_NEAR(eval({5.0, 2.0, 0.0}, {1.0, 2.0, 2.0, 0.5, 0.0}, 0.0, CbfPoint{}, grad), 2.0, 1e-12);
  EXPECT_NEAR(eval({1.0, -1.0, 0.0}, {1.0, 2.0, 2.0, 0.5, 0.0}, 0.0, CbfPoint{}, grad), 2.5, 1e-12);
  CbfPoint user{true, 1.0, 0.0};
  EXPECT_NEAR(eval({0.0, 0.0, 0.0}, {-3.0, 0.0, 1.0, 1.0, 0.0}, 0.2, user, grad), 0.8, 1e-12);
}

TEST(MpcCbf, GradientMatchesFiniteDifferences) {
  const std::vector<double> ellipse{0.4, -0.3, 0.9, 0.35, 0.7};
  const CbfPoint user{true, 0.8, 0.3};
  const std::vector<double> state{1.7, 0.9, -0.6};
  double grad[3];
  double unused[3];
  eval(state, ellipse, 0.2, user, grad);
  for (int i = 0; i < 3; ++i) {
    auto plus = state;
    auto minus = state;
    plus[i] += 1e-6;
    minus[i] -= 1e-6;
    const double fd =
        (eval(plus, ellipse, 0.2, user, unused) - eval(minus, ellipse, 0.2, user, unused)) / 2e-6;
    EXPECT_NEAR(grad[i], fd, 1e-6);
  }
}

TEST(MpcCbf, TrailerUserHangsFromTheHingeAtTheHeldHeading) {
  // hinge 0.3 behind the centre at (1, 0) facing +x, user 0.6 further along psi = pi/2 (user to
  // hinge), so the user is at (0.7, -0.6); a circle of radius 0.1 at (0.7, -1.6) is 0.9 away
  const double psi = M_PI / 2;
  CbfPoint user;
  user.user = true;
  user.s = 0.3;
  user.length = 0.6;
  user.headings = &psi;
  double grad[3];
  const double h = eval({1.0, 0.0, 0.0}, {0.7, -1.6, 0.1, 0.1, 0.0}, 0.0, user, grad);
  EXPECT_NEAR(h, 0.9, 1e-12);
  EXPECT_NEAR(grad[0], 0.0, 1e-12);
  EXPECT_NEAR(grad[1], 1.0, 1e-12);
  // turning the robot swings the hinge only: d user / d theta = 0.3 (sin 0, -cos 0) = (0, -0.3)
  EXPECT_NEAR(grad[2], -0.3, 1e-12);
}

TEST(MpcCbf, CentreIsFinite) {
  double grad[3];
  CbfPoint paper;
  paper.barrier = BarrierKind::kPaper;
  // eq. 19 along the major axis, the distance towards the nearer minor-axis vertex
  EXPECT_NEAR(eval({1.0, 1.0, 0.0}, {1.0, 1.0, 2.0, 1.0, 0.4}, 0.3, paper, grad), -2.3, 1e-12);
  EXPECT_NEAR(std::hypot(grad[0], grad[1]), 1.0, 1e-12);
  EXPECT_NEAR(eval({1.0, 1.0, 0.0}, {1.0, 1.0, 2.0, 1.0, 0.4}, 0.3, CbfPoint{}, grad), -1.3, 1e-12);
  EXPECT_NEAR(std::hypot(grad[0], grad[1]), 1.0, 1e-12);
}

TEST(MpcCbf, LongThinEllipseEq19OverEstimatesTheDistanceDoesNot) {
  // docs/perception.md: a = 6, b = 0.2, the point 0.9 m along the wall and 0.35 m off its face
  double grad[3];
  CbfPoint paper;
  paper.barrier = BarrierKind::kPaper;
  const std::vector<double> wall{0.0, 0.0, 6.0, 0.2, 0.0};
  EXPECT_NEAR(eval({0.9, 0.55, 0.0}, wall, 0.0, paper, grad), 0.67177, 1e-5);
  EXPECT_NEAR(eval({0.9, 0.55, 0.0}, wall, 0.0, CbfPoint{}, grad), 0.35226, 1e-5);
}

TEST(MpcCbf, LinearisedRowsOfACircle) {
  // robot on the x axis moving away from a unit circle at the origin: h_k = x_k - 1, G_k = (1, 0)
  const std::vector<double> states = {2.0, 0.0, 0.0, 2.1, 0.0, 0.0, 2.2, 0.0, 0.0};
  std::vector<double> ellipses;
  for (int k = 0; k < 3; ++k) {
    ellipses.insert(ellipses.end(), {0.0, 0.0, 1.0, 1.0, 0.0});
  }
  std::vector<double> next(2 * 2 * 2, 7.0);
  std::vector<double> prev(2 * 1 * 2, 7.0);
  std::vector<double> lower(2 * 2, 7.0);
  cbf_rows(states.data(), 2, ellipses.data(), 1, 2, 0.0, CbfPoint{}, 0.5, 0.01, 1e30, next.data(),
           prev.data(), lower.data());
  EXPECT_NEAR(next[0], 1.0, 1e-12);
  EXPECT_NEAR(next[1], 0.0, 1e-12);
  EXPECT_NEAR(next[2], 1.0, 1e-12);
  EXPECT_NEAR(prev[0], -0.5, 1e-12);
  EXPECT_NEAR(prev[1], 0.0, 1e-12);
  // lower_0 = G x1 - h1 + margin + (1 - beta) h0; lower_1 adds (1 - beta)(h1 - G x1)
  EXPECT_NEAR(lower[0], 2.1 - 1.1 + 0.01 + 0.5 * 1.0, 1e-12);
  EXPECT_NEAR(lower[1], 2.2 - 1.2 + 0.01 + 0.5 * (1.1 - 2.1), 1e-12);
  // the unused slot is switched off
  for (int i = 4; i < 8; ++i) {
    EXPECT_EQ(next[i], 0.0);
  }
  EXPECT_EQ(prev[2], 0.0);
  EXPECT_EQ(prev[3], 0.0);
  EXPECT_EQ(lower[2], -1e30);
  EXPECT_EQ(lower[3], -1e30);
}

}  // namespace
}  // namespace hexguide
