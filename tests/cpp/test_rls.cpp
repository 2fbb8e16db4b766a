#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "hexguide/rls.hpp"

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// A well-conditioned random matrix: an orthogonal factor times singular values in [0.5, 2].
MatrixXd well_conditioned(int rows, int cols, std::mt19937& rng) {
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> sv(0.5, 2.0);
  MatrixXd a(rows, cols);
  for (int i = 0; i < a.size(); ++i) a.data()[i] = normal(rng);
  Eigen::HouseholderQR<MatrixXd> qr(a);
  MatrixXd q = qr.householderQ() * MatrixXd::Identity(rows, cols);
  VectorXd s(cols);
  for (int i = 0; i < cols; ++i) s(i) = sv(rng);
  MatrixXd b(cols, cols);
  for (int i = 0; i < b.size(); ++i) b.data()[i] = normal(rng);
  Eigen::HouseholderQR<MatrixXd> qr2(b);
  MatrixXd v = qr2.householderQ();
  return q * s.asDiagonal() * v.transpose();
}

MatrixXd random_spd(int n, std::mt19937& rng, double lo, double hi) {
  MatrixXd q = well_conditioned(n, n, rng);
  Eigen::HouseholderQR<MatrixXd> qr(q);
  MatrixXd u = qr.householderQ();
  std::uniform_real_distribution<double> ev(lo, hi);
  VectorXd d(n);
  for (int i = 0; i < n; ++i) d(i) = ev(rng);
  MatrixXd m = u * d.asDiagonal() * u.transpose();
  return 0.5 * (m + m.transpose());
}

double rel(const VectorXd& a, const VectorXd& b) { return (a - b).norm() / b.norm(); }

TEST(Rls, MatchesWeightedBatchLeastSquares) {
  std::mt19937 rng(7);
  std::normal_distribution<double> normal;
  const int n = 24;
  for (double alpha : {1.0, 0.98, 0.9}) {
    const MatrixXd D = random_spd(n, rng, 0.2, 5.0);
    const MatrixXd P0 = random_spd(n, rng, 0.5, 50.0);
    VectorXd x0(n), truth(n);
    for (int i = 0; i < n; ++i) {
      x0(i) = normal(rng);
      truth(i) = 10.0 * normal(rng);
    }
    hexguide::RlsEstimator rls(n, alpha, D, x0, P0);
    const MatrixXd P0inv = P0.inverse();
    MatrixXd A = P0inv;
    VectorXd b = P0inv * x0;
    for (int k = 0; k < 60; ++k) {
      const MatrixXd H = well_conditioned(n, n, rng);
      VectorXd y = H * truth;
      for (int i = 0; i < n; ++i) y(i) += normal(rng);
      ASSERT_TRUE(rls.update(H, y));
      A = alpha * A + H.transpose() * D * H;
      b = alpha * b + H.transpose() * D * y;
      const VectorXd batch = A.ldlt().solve(b);
      ASSERT_LT(rel(rls.estimate(), batch), 1e-8) << "alpha " << alpha << " step " << k;
      const MatrixXd P = A.inverse();
      ASSERT_LT((rls.covariance() - P).norm() / P.norm(), 1e-8);
    }
  }
}

TEST(Rls, ScalarMeasurementsMatchBatch) {
  std::mt19937 rng(3);
  std::normal_distribution<double> normal;
  const int n = 5;
  hexguide::RlsEstimator rls(n, 0.95);
  MatrixXd A = MatrixXd::Identity(n, n);
  VectorXd b = VectorXd::Zero(n);
  for (int k = 0; k < 200; ++k) {
    MatrixXd H(1, n);
    for (int i = 0; i < n; ++i) H(0, i) = normal(rng);
    VectorXd y(1);
    y(0) = normal(rng);
    ASSERT_TRUE(rls.update(H, y));
    A = 0.95 * A + H.transpose() * H;
    b = 0.95 * b + H.transpose() * y;
  }
  EXPECT_LT(rel(rls.estimate(), A.ldlt().solve(b)), 1e-8);
}

// The long run's length: 10^6 updates natively; 2 * 10^4 with HEXGUIDE_TEST_SHORT set (the
// cross-test under qemu, where 10^6 take minutes). alpha^k forgets the prior within a few hundred
// updates, so the short run checks the same steady state.
int long_run_updates() {
  const char* short_mode = std::getenv("HEXGUIDE_TEST_SHORT");
  return short_mode != nullptr && std::string(short_mode) != "" && std::string(short_mode) != "0"
             ? 20000
             : 1000000;
}

// 10^6 hexapod-sized updates: P must stay symmetric positive definite and track the batch
// steady state.
TEST(Rls, CovarianceStaysSpdOverAMillionUpdates) {
  const int updates = long_run_updates();
  const int check_every = updates / 10;
  std::mt19937 rng(11);
  std::normal_distribution<double> normal;
  const int n = 24;
  const double alpha = 0.99;
  // A small pool of regressors, cycled, keeps the test fast while exciting every direction.
  std::vector<MatrixXd> pool;
  for (int i = 0; i < 16; ++i) pool.push_back(well_conditioned(n, n, rng));
  MatrixXd D = MatrixXd::Identity(n, n) * 400.0;
  hexguide::RlsEstimator rls(n, alpha, D, VectorXd(), MatrixXd::Identity(n, n) * 1e4);
  VectorXd truth(n);
  for (int i = 0; i < n; ++i) truth(i) = 20.0 * normal(rng);
  VectorXd y(n);
  double min_eig = std::numeric_limits<double>::infinity();
  for (int k = 0; k < updates; ++k) {
    const MatrixXd& H = pool[static_cast<std::size_t>(k) % pool.size()];
    y = H * truth;
    for (int i = 0; i < n; ++i) y(i) += 0.05 * normal(rng);
    ASSERT_TRUE(rls.update(H, y));
    if (k % check_every == check_every - 1) {
      const MatrixXd& P = rls.covariance();
      ASSERT_EQ((P - P.transpose()).cwiseAbs().maxCoeff(), 0.0);
      Eigen::SelfAdjointEigenSolver<MatrixXd> eig(P);
      min_eig = std::min(min_eig, eig.eigenvalues().minCoeff());
      ASSERT_GT(eig.eigenvalues().minCoeff(), 0.0);
      ASSERT_TRUE(std::isfinite(eig.eigenvalues().maxCoeff()));
    }
  }
  // Steady state: P^-1 = sum_k alpha^k H_k^T D H_k over the cycled pool.
  MatrixXd info = MatrixXd::Zero(n, n);
  const int m = static_cast<int>(pool.size());
  for (int j = 0; j < m; ++j) {
    // Regressor used j samples ago, weighted alpha^j / (1 - alpha^m) for the whole cycle.
    const int idx = ((updates - 1 - j) % m + m) % m;
    info += std::pow(alpha, j) / (1.0 - std::pow(alpha, m)) * pool[idx].transpose() * D * pool[idx];
  }
  const MatrixXd P_ss = info.inverse();
  EXPECT_LT((rls.covariance() - P_ss).norm() / P_ss.norm(), 1e-6);
  EXPECT_LT(rel(rls.estimate(), truth), 1e-3);
  EXPECT_EQ(rls.accepted(), updates);
  EXPECT_EQ(rls.covariance_repairs(), 0);
  EXPECT_GT(min_eig, 0.0);
}

// A measurement far more precise than the prior along one direction makes P - K S K^T cancel
// to rounding; the update must still leave P symmetric positive definite.
TEST(Rls, CovarianceStaysSpdUnderCatastrophicCancellation) {
  MatrixXd P0 = MatrixXd::Identity(3, 3);
  P0(0, 0) = 1e16;
  P0(0, 1) = P0(1, 0) = 0.9999999e8;
  MatrixXd D = MatrixXd::Identity(1, 1) * 1e16;
  hexguide::RlsEstimator rls(3, 0.999, D, VectorXd(), P0);
  std::mt19937 rng(5);
  std::normal_distribution<double> normal;
  for (int k = 0; k < 2000; ++k) {
    MatrixXd H = MatrixXd::Zero(1, 3);
    H(0, 0) = 1.0;
    H(0, k % 3) += 1e-9 * normal(rng);
    VectorXd y(1);
    y(0) = normal(rng);
    rls.update(H, y);
    Eigen::LLT<MatrixXd> llt(rls.covariance());
    ASSERT_EQ(llt.info(), Eigen::Success) << "step " << k;
    ASSERT_EQ((rls.covariance() - rls.covariance().transpose()).cwiseAbs().maxCoeff(), 0.0);
    ASSERT_TRUE(rls.estimate().allFinite());
  }
  std::cout << "covariance repairs: " << rls.covariance_repairs() << "\n";
}

TEST(Rls, NonFiniteSamplesAreRejectedAndCounted) {
  hexguide::RlsEstimator rls(3, 0.9);
  MatrixXd H = MatrixXd::Identity(3, 3);
  VectorXd y = VectorXd::Ones(3);
  ASSERT_TRUE(rls.update(H, y));
  const VectorXd before = rls.estimate();
  const MatrixXd P_before = rls.covariance();
  y(1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(rls.update(H, y));
  y(1) = 1.0;
  H(2, 0) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(rls.update(H, y));
  EXPECT_EQ(rls.rejected_nonfinite(), 2);
  EXPECT_EQ(rls.accepted(), 1);
  EXPECT_EQ(rls.estimate(), before);
  EXPECT_EQ(rls.covariance(), P_before);
}

TEST(Rls, RejectsBadConstruction) {
  EXPECT_THROW(hexguide::RlsEstimator(0, 0.9), std::invalid_argument);
  EXPECT_THROW(hexguide::RlsEstimator(3, 0.0), std::invalid_argument);
  EXPECT_THROW(hexguide::RlsEstimator(3, 1.5), std::invalid_argument);
  EXPECT_THROW(hexguide::RlsEstimator(3, std::nan("")), std::invalid_argument);
  MatrixXd notspd = MatrixXd::Identity(3, 3);
  notspd(1, 1) = -1.0;
  EXPECT_THROW(hexguide::RlsEstimator(3, 0.9, notspd), std::invalid_argument);
  MatrixXd asym = MatrixXd::Identity(3, 3);
  asym(0, 1) = 0.5;
  EXPECT_THROW(hexguide::RlsEstimator(3, 0.9, asym), std::invalid_argument);
  EXPECT_THROW(hexguide::RlsEstimator(3, 0.9, MatrixXd(), VectorXd::Zero(2)),
               std::invalid_argument);
  EXPECT_THROW(hexguide::RlsEstimator(3, 0.9, MatrixXd(), VectorXd(), notspd),
               std::invalid_argument);
  hexguide::RlsEstimator rls(3, 0.9, MatrixXd::Identity(2, 2));
  EXPECT_THROW(rls.update(MatrixXd::Identity(3, 3), VectorXd::Zero(3)), std::invalid_argument);
  EXPECT_THROW(rls.update(MatrixXd::Zero(2, 3), VectorXd::Zero(3)), std::invalid_argument);
}

}  // namespace
