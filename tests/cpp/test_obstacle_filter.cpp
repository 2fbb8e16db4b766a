#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include "hexguide/obstacle_filter.hpp"

namespace hexguide {
namespace {

constexpr double kPi = 3.14159265358979323846;

EllipseVector ellipse(double x, double y, double a, double b, double theta) {
  EllipseVector e;
  e << x, y, a, b, theta;
  return e;
}

TEST(ObstacleFilter, TransitionIsEq32AndComposes) {
  const ObstacleCovariance A = obstacle_transition(0.1);
  EXPECT_DOUBLE_EQ(A(0, 2), 0.1);
  EXPECT_DOUBLE_EQ(A(0, 4), 0.005);
  EXPECT_DOUBLE_EQ(A(3, 5), 0.1);
  const Eigen::Matrix3d shape = A.bottomRightCorner<3, 3>();
  const Eigen::Matrix<double, 3, 6> coupling = A.bottomLeftCorner<3, 6>();
  EXPECT_TRUE(shape.isIdentity());
  EXPECT_TRUE(coupling.isZero());
  EXPECT_TRUE((obstacle_transition(0.1) * obstacle_transition(0.25))
                  .isApprox(obstacle_transition(0.35), 1e-12));
}

TEST(ObstacleFilter, ProcessNoiseComposesExactly) {
  const ObstacleFilterConfig config;
  for (MotionModel m :
       {MotionModel::kStatic, MotionModel::kConstantVelocity, MotionModel::kConstantAcceleration}) {
    const double t1 = 0.07, t2 = 0.19;
    const ObstacleCovariance A2 = obstacle_transition(t2);
    ObstacleCovariance Q1 = obstacle_process_noise(m, t1, config);
    if (m == MotionModel::kStatic) {  // pinned components do not propagate
      const Eigen::Matrix4d pinned = Q1.block<4, 4>(2, 2);
      EXPECT_TRUE(pinned.isZero());
    }
    const ObstacleCovariance composed =
        A2 * Q1 * A2.transpose() + obstacle_process_noise(m, t2, config);
    if (m != MotionModel::kStatic) {
      EXPECT_TRUE(composed.isApprox(obstacle_process_noise(m, t1 + t2, config), 1e-12));
    }
    EXPECT_TRUE(Q1.isApprox(Q1.transpose()));
    EXPECT_GE(Eigen::SelfAdjointEigenSolver<ObstacleCovariance>(Q1).eigenvalues().minCoeff(),
              -1e-15);
  }
}

TEST(ObstacleFilter, NormalizeEllipse) {
  const EllipseVector n = normalize_ellipse(ellipse(1, 2, 0.2, 0.5, 0.3));
  EXPECT_DOUBLE_EQ(n(2), 0.5);
  EXPECT_DOUBLE_EQ(n(3), 0.2);
  EXPECT_NEAR(n(4), 0.3 + kPi / 2 - kPi, 1e-12);
  EXPECT_NEAR(normalize_ellipse(ellipse(0, 0, 1, 0.5, -kPi / 2))(4), kPi / 2, 1e-12);
  EXPECT_NEAR(normalize_ellipse(ellipse(0, 0, 1, 0.5, 7 * kPi + 0.1))(4), 0.1, 1e-9);
}

TEST(ObstacleFilter, AlignPicksTheLabellingNearTheTrack) {
  const ObstacleFilterConfig config;
  const EllipseVector z =
      align_ellipse(ellipse(0, 0, 0.6, 0.3, kPi / 2 - 0.05), 0.3, 0.6, 0.05 - kPi, config);
  EXPECT_DOUBLE_EQ(z(2), 0.3);
  EXPECT_DOUBLE_EQ(z(3), 0.6);
  EXPECT_NEAR(z(4), -kPi - 0.05, 1e-12);
}

TEST(ObstacleFilter, StaticObstacleStaysStill) {
  const ObstacleFilterConfig config;
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.02);
  ObstacleFilter f(config, ellipse(2, 1, 0.4, 0.25, 0.5));
  for (int k = 1; k <= 50; ++k) {
    f.predict(0.1);
    f.update(ellipse(2 + noise(rng), 1 + noise(rng), 0.4 + noise(rng), 0.25 + noise(rng),
                     0.5 + noise(rng)));
    if (k >= 10) {
      EXPECT_LT(f.state().segment<2>(2).norm(), 0.05) << "frame " << k;
    }
  }
  EXPECT_GT(f.probabilities()[0], 0.5);
  std::vector<double> out(21 * 5);
  f.predict_horizon(20, 0.1, 0.0, out.data());
  EXPECT_NEAR(out[20 * 5 + 0], 2.0, 0.1);
  EXPECT_NEAR(out[20 * 5 + 1], 1.0, 0.1);
}

TEST(ObstacleFilter, WalkerVelocityAndCovarianceStaysSymmetric) {
  const ObstacleFilterConfig config;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.02);
  ObstacleFilter f(config, ellipse(0, 0, 0.3, 0.2, 0));
  for (int k = 1; k <= 30; ++k) {
    f.predict(0.1);
    f.update(ellipse(0.15 * k + noise(rng), noise(rng), 0.3, 0.2, 0));
    for (int j = 0; j < kMotionModels; ++j) {
      const ObstacleCovariance& P = f.model_covariance(static_cast<MotionModel>(j));
      EXPECT_TRUE(P.isApprox(P.transpose(), 1e-12));
      EXPECT_GE(Eigen::SelfAdjointEigenSolver<ObstacleCovariance>(P).eigenvalues().minCoeff(),
                -1e-12);
    }
  }
  EXPECT_NEAR(f.state()(2), 1.5, 0.1);
  EXPECT_NEAR(f.state()(3), 0.0, 0.1);
  std::vector<double> plain(11 * 5), inflated(11 * 5);
  f.predict_horizon(10, 0.1, 0.0, plain.data());
  f.predict_horizon(10, 0.1, 2.0, inflated.data());
  EXPECT_NEAR(plain[10 * 5], 0.15 * 30 + 1.5, 0.15);
  EXPECT_GT(inflated[10 * 5 + 2] - plain[10 * 5 + 2], inflated[2] - plain[2]);
}

TEST(ObstacleFilter, OneModelAloneStaysOneFilterAndTheStaticOneStaysStill) {
  // the paper's single constant-acceleration filter: its probability stays 1 and every model's
  // view is that filter; the static model alone never learns the walker's velocity
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.02);
  for (int single = 0; single < kMotionModels; ++single) {
    ObstacleFilterConfig config;
    config.single_model = single;
    ObstacleFilter f(config, ellipse(0, 0, 0.3, 0.2, 0));
    for (int k = 1; k <= 30; ++k) {
      f.predict(0.1);
      f.update(ellipse(0.15 * k + noise(rng), noise(rng), 0.3, 0.2, 0));
      for (int j = 0; j < kMotionModels; ++j) {
        EXPECT_EQ(f.probabilities()[j], j == single ? 1.0 : 0.0);
        EXPECT_EQ(f.model_state(static_cast<MotionModel>(j)), f.state());
      }
    }
    if (single == 0) {
      EXPECT_EQ(f.state().segment<4>(2).norm(), 0.0);
    } else {
      EXPECT_NEAR(f.state()(2), 1.5, 0.15) << "model " << single;
    }
  }
}

TEST(ObstacleFilter, RejectsBadInput) {
  ObstacleFilterConfig config;
  ObstacleFilter f(config, ellipse(0, 0, 0.3, 0.2, 0));
  EXPECT_THROW(f.predict(-0.1), std::invalid_argument);
  EXPECT_THROW(f.update(ellipse(NAN, 0, 0.3, 0.2, 0)), std::invalid_argument);
  EXPECT_THROW(f.update(ellipse(0, 0, -0.3, 0.2, 0)), std::invalid_argument);
  EXPECT_THROW(ObstacleFilter(config, ellipse(0, 0, 0.0, 0.0, 0)), std::invalid_argument);
  config.leave_rate[1] = -1.0;
  EXPECT_THROW(config.validate(), std::invalid_argument);
  config.leave_rate[1] = 0.1;
  for (int bad : {-2, kMotionModels}) {
    config.single_model = bad;
    EXPECT_THROW(config.validate(), std::invalid_argument) << bad;
  }
}

TEST(ObstacleTrackSet, LifecycleAndIds) {
  TrackLifecycleConfig lifecycle;
  lifecycle.confirm_hits = 3;
  lifecycle.coast_timeout = 0.35;
  ObstacleTrackSet set(ObstacleFilterConfig{}, lifecycle);
  const double det[5] = {1, 1, 0.4, 0.3, 0};
  set.advance(0.0);
  set.apply({}, {}, det, 1);
  ASSERT_EQ(set.size(), 1);
  EXPECT_EQ(set.status(0), TrackStatus::kTentative);
  for (int k = 1; k <= 2; ++k) {
    set.advance(0.1 * k);
    set.apply({0}, {0}, det, 1);
  }
  EXPECT_EQ(set.status(0), TrackStatus::kConfirmed);
  EXPECT_EQ(set.reported(false).size(), 1u);
  set.advance(0.3);
  set.apply({}, {}, det, 0);
  EXPECT_EQ(set.status(0), TrackStatus::kCoasting);
  set.advance(0.6);
  set.apply({}, {}, det, 0);
  EXPECT_EQ(set.size(), 0);
  set.advance(0.7);
  set.apply({}, {}, det, 1);
  EXPECT_EQ(set.id(0), 1);
  EXPECT_THROW(set.advance(0.7), std::invalid_argument);
  EXPECT_THROW(set.apply({0, 0}, {0, 0}, det, 1), std::invalid_argument);
  EXPECT_THROW(set.apply({3}, {0}, det, 1), std::invalid_argument);
}

TEST(ObstacleTrackSet, EraseRemovesTheGivenRowsAndKeepsTheOthersInOrder) {
  ObstacleTrackSet set(ObstacleFilterConfig{}, TrackLifecycleConfig{});
  const double det[15] = {0, 0, 0.3, 0.2, 0, 1, 0, 0.3, 0.2, 0, 2, 0, 0.3, 0.2, 0};
  set.advance(0.0);
  set.apply({}, {}, det, 3);
  set.erase({1, 1});
  ASSERT_EQ(set.size(), 2);
  EXPECT_EQ(set.id(0), 0);
  EXPECT_EQ(set.id(1), 2);
  EXPECT_DOUBLE_EQ(set.filter(1).state()(0), 2.0);
  EXPECT_THROW(set.erase({2}), std::invalid_argument);
  EXPECT_THROW(set.erase({-1}), std::invalid_argument);
  EXPECT_EQ(set.size(), 2);
  set.erase({});
  EXPECT_EQ(set.size(), 2);
}

TEST(ObstacleTrackSet, GatedDistancesTightenForConfidentTracks) {
  TrackLifecycleConfig lifecycle;
  ObstacleTrackSet set(ObstacleFilterConfig{}, lifecycle);
  const double first[5] = {0, 0, 0.4, 0.3, 0};
  set.advance(0.0);
  set.apply({}, {}, first, 1);
  set.advance(0.1);
  const double probe[10] = {0.3, 0, 0.4, 0.3, 0, 0, 0.9, 0.4, 0.3, 0};
  double young[2];
  set.gated_distances(probe, 2, 1.0, 4.0, -1.0, young);
  // A new track's velocity is unknown: its gate is 4 sigma, about 0.5 m, below d_max.
  const double young_gate = 4.0 * set.filter(0).centre_sigma();
  EXPECT_GT(young_gate, 0.3);
  EXPECT_LT(young_gate, 0.9);
  EXPECT_NEAR(young[0], 0.3, 1e-12);
  EXPECT_EQ(young[1], -1.0);
  for (int k = 1; k <= 30; ++k) {
    set.apply({0}, {0}, first, 1);
    set.advance(0.1 * (k + 1));
  }
  double settled[2];
  set.gated_distances(probe, 2, 1.0, 4.0, -1.0, settled);
  EXPECT_EQ(settled[0], -1.0);  // 0.3 m is many sigma off a box seen for 3 s
  EXPECT_EQ(settled[1], -1.0);
  const double sigma = set.filter(0).centre_sigma();
  EXPECT_GT(sigma, ObstacleFilterConfig{}.sigma_position);
  EXPECT_LT(sigma, 0.07);
}

}  // namespace
}  // namespace hexguide
