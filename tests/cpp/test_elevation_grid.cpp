#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

#include "hexguide/elevation_grid.hpp"
#include "hexguide/sobel.hpp"

namespace {

using hexguide::BinaryMatrix;
using hexguide::ElevationMatrix;
using hexguide::GridGeometry;
using hexguide::PointMatrixF;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr double kPi = 3.14159265358979323846;

GridGeometry geometry(double x0, double y0, double res, Eigen::Index nx, Eigen::Index ny) {
  GridGeometry g;
  g.origin_x = x0;
  g.origin_y = y0;
  g.resolution = res;
  g.nx = nx;
  g.ny = ny;
  return g;
}

bool same_or_both_nan(float a, float b) { return (std::isnan(a) && std::isnan(b)) || a == b; }

TEST(ElevationGrid, MaxPerCellMatchesBruteForce) {
  const GridGeometry g = geometry(-3.0, -2.0, 0.25, 24, 16);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> x(-3.5f, 3.5f);
  std::uniform_real_distribution<float> y(-2.5f, 2.5f);
  std::uniform_real_distribution<float> z(-0.3f, 1.8f);
  PointMatrixF points(800, 3);
  for (Eigen::Index i = 0; i < points.rows(); ++i) points.row(i) << x(rng), y(rng), z(rng);

  const ElevationMatrix grid = hexguide::elevation_grid(points, g);
  ElevationMatrix expected = ElevationMatrix::Constant(g.ny, g.nx, kNaN);
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    const double fx = std::floor((points(i, 0) - g.origin_x) / g.resolution);
    const double fy = std::floor((points(i, 1) - g.origin_y) / g.resolution);
    if (fx < 0 || fy < 0 || fx >= g.nx || fy >= g.ny) continue;
    float& cell = expected(static_cast<Eigen::Index>(fy), static_cast<Eigen::Index>(fx));
    cell = std::isnan(cell) ? points(i, 2) : std::max(cell, points(i, 2));
  }
  Eigen::Index empty = 0;
  for (Eigen::Index r = 0; r < g.ny; ++r) {
    for (Eigen::Index c = 0; c < g.nx; ++c) {
      ASSERT_TRUE(same_or_both_nan(grid(r, c), expected(r, c))) << r << "," << c;
      empty += std::isnan(grid(r, c)) ? 1 : 0;
    }
  }
  EXPECT_GT(empty, 0);  // the test exercises unknown cells too
  EXPECT_LT(empty, g.nx * g.ny);
}

TEST(ElevationGrid, RowIsYAndColumnIsX) {
  const GridGeometry g = geometry(0.0, 0.0, 1.0, 4, 3);
  PointMatrixF points(1, 3);
  points << 2.5f, 1.5f, 0.7f;  // the centre of cell ix = 2, iy = 1
  const ElevationMatrix grid = hexguide::elevation_grid(points, g);
  EXPECT_FLOAT_EQ(grid(1, 2), 0.7f);
  EXPECT_EQ(grid.array().isNaN().count(), 11);
}

TEST(ElevationGrid, AcceptLimitNonFiniteAndOutsidePointsAreSkipped) {
  const GridGeometry g = geometry(0.0, 0.0, 1.0, 2, 2);
  PointMatrixF points(6, 3);
  points << 0.5f, 0.5f, 0.04f,  // binned
      0.5f, 0.5f, 0.90f,        // above z_accept
      1.5f, 0.5f, kNaN,         // no-return
      2.0f, 0.5f, 0.1f,         // on the far edge: outside
      -0.01f, 0.5f, 0.1f,       // just outside
      1.5f, 1.5f, -std::numeric_limits<float>::infinity();
  ElevationMatrix grid(2, 2);
  hexguide::reset_elevation(grid);
  EXPECT_EQ(hexguide::accumulate_max(points, g, grid, 0.05f), 1u);
  EXPECT_FLOAT_EQ(grid(0, 0), 0.04f);
  EXPECT_EQ(grid.array().isNaN().count(), 3);
  // A second pass keeps the running maximum.
  EXPECT_EQ(hexguide::accumulate_max(points, g, grid), 2u);
  EXPECT_FLOAT_EQ(grid(0, 0), 0.90f);
}

TEST(ElevationGrid, CenteredGridIsSnappedAndSized) {
  const GridGeometry g = hexguide::centered_grid(1.23, -4.56, 15.0, 0.05);
  EXPECT_EQ(g.nx, 300);
  EXPECT_EQ(g.ny, 300);
  EXPECT_NEAR(std::remainder(g.origin_x, 0.05), 0.0, 1e-9);
  EXPECT_NEAR(std::remainder(g.origin_y, 0.05), 0.0, 1e-9);
  EXPECT_LE(std::abs(g.origin_x + 7.5 - 1.23), 0.025 + 1e-12);
  EXPECT_LE(std::abs(g.origin_y + 7.5 + 4.56), 0.025 + 1e-12);
  EXPECT_EQ(hexguide::centered_grid(0.0, 0.0, 15.0, 15.0 / 900.0).nx, 900);
  EXPECT_THROW(hexguide::centered_grid(0.0, 0.0, 15.0, 0.0), std::invalid_argument);
  EXPECT_THROW(hexguide::centered_grid(0.0, 0.0, -1.0, 0.1), std::invalid_argument);
  const auto box = hexguide::crop_box_of(g, -0.5, 2.0);
  EXPECT_NEAR(box.size, 15.0, 1e-9);
  EXPECT_NEAR(box.center_x, g.origin_x + 7.5, 1e-9);
}

TEST(ElevationGrid, RejectsBadGeometryAndShape) {
  const PointMatrixF points = PointMatrixF::Zero(3, 3);
  EXPECT_THROW(hexguide::elevation_grid(points, geometry(0, 0, 0.0, 3, 3)), std::invalid_argument);
  EXPECT_THROW(hexguide::elevation_grid(points, geometry(0, 0, -0.1, 3, 3)), std::invalid_argument);
  EXPECT_THROW(hexguide::elevation_grid(points, geometry(0, 0, 0.1, 0, 3)), std::invalid_argument);
  ElevationMatrix wrong(3, 4);
  EXPECT_THROW(hexguide::accumulate_max(points, geometry(0, 0, 0.1, 3, 3), wrong),
               std::invalid_argument);
}

TEST(ElevationGrid, CompactGroundKeepsEveryCellMaximum) {
  // Ground returns along rings, in ring order, as a spinning LiDAR gives them.
  std::mt19937 rng(3);
  std::normal_distribution<float> noise(0.0f, 0.01f);
  std::vector<float> xyz;
  for (int ring = 0; ring < 8; ++ring) {
    const double radius = 1.7 + 0.6 * ring;
    for (int a = 0; a < 1800; ++a) {
      // Measured ranges are never exact: a point exactly on a cell edge could fall on either
      // side under a different origin's rounding.
      const double angle = (a + 0.37) * 2.0 * kPi / 1800.0 + 0.01 * noise(rng);
      xyz.push_back(static_cast<float>(radius * std::cos(angle)));
      xyz.push_back(static_cast<float>(radius * std::sin(angle)));
      xyz.push_back(a % 97 == 0 ? 0.5f : noise(rng));  // a few obstacle returns too
    }
  }
  const std::size_t n = xyz.size() / 3;
  for (const double res : {0.1, 0.05, 15.0 / 900.0}) {
    const GridGeometry g = hexguide::centered_grid(0.2, -0.1, 15.0, res);
    std::vector<float> records(xyz.size());
    const std::size_t m = hexguide::compact_ground(xyz.data(), n, g, 0.05f, records.data());
    EXPECT_LT(m, n);
    // Binned into the next frame's grid (moved by whole cells), records and points agree.
    GridGeometry next = g;
    next.origin_x += 7 * res;
    next.origin_y -= 3 * res;
    ElevationMatrix from_points(next.ny, next.nx), from_records(next.ny, next.nx);
    hexguide::reset_elevation(from_points);
    hexguide::reset_elevation(from_records);
    hexguide::accumulate_max(xyz.data(), n, 3, next, from_points, 0.05f);
    hexguide::accumulate_max(records.data(), m, 3, next, from_records);
    for (Eigen::Index i = 0; i < from_points.size(); ++i) {
      ASSERT_TRUE(same_or_both_nan(from_points.data()[i], from_records.data()[i]))
          << "res " << res << " cell " << i;
    }
  }
}

// z = a x + b y sampled at cell centres.
ElevationMatrix plane(double a, double b, double res, Eigen::Index nx, Eigen::Index ny) {
  ElevationMatrix q(ny, nx);
  for (Eigen::Index r = 0; r < ny; ++r) {
    for (Eigen::Index c = 0; c < nx; ++c) {
      q(r, c) = static_cast<float>(a * (c + 0.5) * res + b * (r + 0.5) * res);
    }
  }
  return q;
}

TEST(Sobel, PlaneGivesItsSlopeInside) {
  const double res = 0.1;
  const ElevationMatrix q = plane(0.3, -0.4, res, 12, 9);
  ElevationMatrix s(9, 12);
  hexguide::sobel_gradient(q, res, s);
  for (Eigen::Index r = 1; r + 1 < 9; ++r) {
    for (Eigen::Index c = 1; c + 1 < 12; ++c) {
      EXPECT_NEAR(s(r, c), 0.5, 1e-5) << r << "," << c;
    }
  }
  // At a corner the repeated edge halves both one-sided differences: hypot(0.15, 0.2).
  EXPECT_NEAR(s(0, 0), 0.25, 1e-5);
}

TEST(Sobel, StepMatchesHandComputedKernel) {
  // A 0.2 m step between columns 2 and 3 of a 5 x 6 grid.
  ElevationMatrix q = ElevationMatrix::Zero(5, 6);
  q.rightCols(3).setConstant(0.2f);
  ElevationMatrix s(5, 6);
  const double res = 0.05;
  hexguide::sobel_gradient(q, res, s);
  // Columns 2 and 3 see the step with weights 1 + 2 + 1: 0.8 / (8 * 0.05) = 2.
  for (Eigen::Index r = 0; r < 5; ++r) {
    EXPECT_NEAR(s(r, 2), 2.0, 1e-5);
    EXPECT_NEAR(s(r, 3), 2.0, 1e-5);
    EXPECT_NEAR(s(r, 0), 0.0, 1e-6);
    EXPECT_NEAR(s(r, 5), 0.0, 1e-6);
  }
}

TEST(Sobel, NanTouchesExactlyItsStencil) {
  ElevationMatrix q = plane(0.1, 0.2, 0.1, 7, 6);
  q(2, 3) = kNaN;
  ElevationMatrix s(6, 7);
  hexguide::sobel_gradient(q, 0.1, s);
  for (Eigen::Index r = 0; r < 6; ++r) {
    for (Eigen::Index c = 0; c < 7; ++c) {
      const bool touched = std::abs(r - 2) <= 1 && std::abs(c - 3) <= 1;
      EXPECT_EQ(std::isnan(s(r, c)), touched) << r << "," << c;
    }
  }
}

TEST(Sobel, SingleRowAndColumnGridsHaveZeroGradient) {
  ElevationMatrix q = ElevationMatrix::Constant(1, 1, 0.4f);
  ElevationMatrix s(1, 1);
  hexguide::sobel_gradient(q, 0.1, s);
  EXPECT_EQ(s(0, 0), 0.0f);
  ElevationMatrix row = plane(1.0, 0.0, 0.1, 5, 1);
  ElevationMatrix srow(1, 5);
  hexguide::sobel_gradient(row, 0.1, srow);
  EXPECT_NEAR(srow(0, 2), 1.0, 1e-5);  // the repeated row adds nothing to gy
}

TEST(Binarize, IsHeightOrGradientAndUnknownIsNeverObstacle) {
  ElevationMatrix q(1, 5);
  ElevationMatrix s(1, 5);
  q << 0.30f, 0.05f, 0.05f, kNaN, 0.05f;
  s << 0.00f, 2.00f, 0.50f, 5.0f, kNaN;
  BinaryMatrix g(1, 5);
  EXPECT_EQ(hexguide::binarize(q, s, 0.15f, 1.0f, g), 2u);
  EXPECT_EQ(g(0, 0), 1);  // height alone
  EXPECT_EQ(g(0, 1), 1);  // gradient alone
  EXPECT_EQ(g(0, 2), 0);  // neither
  EXPECT_EQ(g(0, 3), 0);  // unknown cell
  EXPECT_EQ(g(0, 4), 0);  // known low cell, no gradient evidence
  EXPECT_THROW(hexguide::binarize(q, s, kNaN, 1.0f, g), std::invalid_argument);
}

TEST(Binarize, FusedPassEqualsSeparateCalls) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> z(0.0f, 0.3f);
  std::bernoulli_distribution unknown(0.2);
  ElevationMatrix q(40, 33);
  for (Eigen::Index i = 0; i < q.size(); ++i) q.data()[i] = unknown(rng) ? kNaN : z(rng);
  ElevationMatrix s1(40, 33), s2(40, 33);
  BinaryMatrix g1(40, 33), g2(40, 33);
  hexguide::sobel_gradient(q, 0.05, s1);
  const auto n1 = hexguide::binarize(q, s1, 0.15f, 1.5f, g1);
  const auto n2 = hexguide::gradient_and_binarize(q, 0.05, 0.15f, 1.5f, s2, g2);
  EXPECT_EQ(n1, n2);
  EXPECT_GT(n1, 0u);
  EXPECT_TRUE(g1 == g2);
  for (Eigen::Index i = 0; i < q.size(); ++i) {
    ASSERT_TRUE(same_or_both_nan(s1.data()[i], s2.data()[i]));
  }
  EXPECT_THROW(hexguide::gradient_and_binarize(q, 0.0, 0.15f, 1.5f, s2, g2), std::invalid_argument);
  ElevationMatrix wrong(3, 3);
  EXPECT_THROW(hexguide::sobel_gradient(q, 0.05, wrong), std::invalid_argument);
}

}  // namespace
