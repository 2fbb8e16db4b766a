#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <vector>

#include "hexguide/bounding_ellipse.hpp"

// CGAL's exact minimum ellipse is the independent optimum. Only this test uses it (header-only
// CGAL with its own exact number type, so nothing to link); the core library never does.
#if __has_include(<CGAL/Min_ellipse_2.h>)
#define HEXGUIDE_HAVE_CGAL 1
#include <CGAL/Cartesian.h>
#include <CGAL/MP_Float.h>
#include <CGAL/Min_ellipse_2.h>
#include <CGAL/Min_ellipse_2_traits_2.h>
#include <CGAL/Quotient.h>
#endif

namespace {

constexpr double kPi = 3.14159265358979323846;

double area(const hexguide::Ellipse& e) { return kPi * e.a * e.b; }

void expect_valid(const hexguide::Ellipse& e) {
  EXPECT_TRUE(std::isfinite(e.cx) && std::isfinite(e.cy) && std::isfinite(e.theta));
  EXPECT_GT(e.b, 0.0);
  EXPECT_GE(e.a, e.b);
  EXPECT_GT(e.theta, -kPi / 2);
  EXPECT_LE(e.theta, kPi / 2);
}

double worst_level(const hexguide::Ellipse& e, const std::vector<Eigen::Vector2d>& points) {
  double worst = 0.0;
  for (const auto& p : points) {
    worst = std::max(worst, hexguide::ellipse_level(e, p.x(), p.y()));
  }
  return worst;
}

#ifdef HEXGUIDE_HAVE_CGAL
// Area of CGAL's exact minimum ellipse of integer points. The conic
// r x^2 + s y^2 + t xy + u x + v y + w = 0 is the boundary; its area is
// pi * |Q(centre)| / sqrt(det M) with M = [[r, t/2], [t/2, s]].
double cgal_area(const std::vector<Eigen::Vector2d>& points) {
  using Kernel = CGAL::Cartesian<CGAL::Quotient<CGAL::MP_Float>>;
  using Point = CGAL::Point_2<Kernel>;
  using MinEllipse = CGAL::Min_ellipse_2<CGAL::Min_ellipse_2_traits_2<Kernel>>;
  std::vector<Point> exact;
  for (const auto& p : points) {
    exact.emplace_back(p.x(), p.y());
  }
  MinEllipse me(exact.begin(), exact.end(), true);
  double r, s, t, u, v, w;
  me.ellipse().double_coefficients(r, s, t, u, v, w);
  Eigen::Matrix2d m;
  m << r, t / 2, t / 2, s;
  if (m.trace() < 0) {
    m = -m;
    u = -u;
    v = -v;
    w = -w;
  }
  const Eigen::Vector2d b(u, v);
  const Eigen::Vector2d centre = -0.5 * m.inverse() * b;
  const double at_centre = w + 0.5 * b.dot(centre);
  return kPi * std::abs(at_centre) / std::sqrt(m.determinant());
}
#endif

std::vector<Eigen::Vector2d> corners_of(const std::vector<std::int32_t>& labels, int cols,
                                        int cluster, double x0, double y0, double res) {
  std::vector<Eigen::Vector2d> corners;
  for (std::size_t i = 0; i < labels.size(); ++i) {
    if (labels[i] != cluster) {
      continue;
    }
    const auto iy = static_cast<double>(static_cast<int>(i) / cols);
    const auto ix = static_cast<double>(static_cast<int>(i) % cols);
    for (const double dx : {0.0, 1.0}) {
      for (const double dy : {0.0, 1.0}) {
        corners.emplace_back(x0 + (ix + dx) * res, y0 + (iy + dy) * res);
      }
    }
  }
  return corners;
}

TEST(BoundingEllipse, OneCellTwoCellsAndALine) {
  const double res = 0.1;
  // Labels 3 x 8: cluster 0 one cell, cluster 1 two cells side by side, cluster 2 a column of 3.
  const std::vector<std::int32_t> labels = {0,  -1, 1,  1,  -1, 2, -1, -1,  //
                                            -1, -1, -1, -1, -1, 2, -1, -1,  //
                                            -1, -1, -1, -1, -1, 2, -1, -1};
  const auto ellipses = hexguide::cluster_ellipses(labels.data(), 3, 8, 1.0, 2.0, res);
  ASSERT_EQ(ellipses.size(), 3U);
  for (const auto& e : ellipses) {
    expect_valid(e);
  }
  const double r2 = std::sqrt(2.0);
  EXPECT_NEAR(ellipses[0].cx, 1.05, 1e-12);
  EXPECT_NEAR(ellipses[0].cy, 2.05, 1e-12);
  EXPECT_NEAR(ellipses[0].a, res / r2, 1e-12);
  EXPECT_NEAR(ellipses[0].b, res / r2, 1e-12);
  // A w x h rectangle's minimum ellipse has semi-axes w / sqrt(2), h / sqrt(2).
  EXPECT_NEAR(ellipses[1].cx, 1.3, 1e-12);
  EXPECT_NEAR(ellipses[1].a, 2 * res / r2, 1e-12);
  EXPECT_NEAR(ellipses[1].b, res / r2, 1e-12);
  EXPECT_NEAR(ellipses[1].theta, 0.0, 1e-12);
  EXPECT_NEAR(ellipses[2].cy, 2.15, 1e-12);
  EXPECT_NEAR(ellipses[2].a, 3 * res / r2, 1e-12);
  EXPECT_NEAR(ellipses[2].b, res / r2, 1e-12);
  EXPECT_NEAR(ellipses[2].theta, kPi / 2, 1e-12);
}

TEST(BoundingEllipse, RectanglesOfCellsMatchCgal) {
  for (const auto& size : {std::pair<int, int>{1, 1}, {1, 2}, {3, 1}, {4, 4}, {7, 2}, {1, 60}}) {
    const int rows = size.first;
    const int cols = size.second;
    const std::vector<std::int32_t> labels(static_cast<std::size_t>(rows * cols), 0);
    const auto ellipses = hexguide::cluster_ellipses(labels.data(), rows, cols, 0.0, 0.0, 1.0);
    ASSERT_EQ(ellipses.size(), 1U);
    expect_valid(ellipses[0]);
    const auto corners = corners_of(labels, cols, 0, 0.0, 0.0, 1.0);
    EXPECT_LE(worst_level(ellipses[0], corners), 1.0 + 1e-9);
    EXPECT_GE(worst_level(ellipses[0], corners), 1.0 - 1e-9);
#ifdef HEXGUIDE_HAVE_CGAL
    EXPECT_NEAR(area(ellipses[0]) / cgal_area(corners), 1.0, 1e-9) << rows << "x" << cols;
#endif
  }
}

TEST(BoundingEllipse, DiagonalLineOfCellsIsNonDegenerate) {
  const int n = 40;
  std::vector<std::int32_t> labels(n * n, -1);
  for (int i = 0; i < n; ++i) {
    labels[static_cast<std::size_t>(i * n + i)] = 0;
  }
  const auto ellipses = hexguide::cluster_ellipses(labels.data(), n, n, 0.0, 0.0, 1.0);
  ASSERT_EQ(ellipses.size(), 1U);
  expect_valid(ellipses[0]);
  EXPECT_NEAR(ellipses[0].theta, kPi / 4, 1e-9);
  EXPECT_GT(ellipses[0].b, 0.5);
  EXPECT_LE(worst_level(ellipses[0], corners_of(labels, n, 0, 0.0, 0.0, 1.0)), 1.0 + 1e-9);
}

TEST(BoundingEllipse, RandomClustersContainEveryCornerAndMatchCgal) {
  std::mt19937 rng(21);
  for (int trial = 0; trial < 60; ++trial) {
    const int rows = std::uniform_int_distribution<int>(1, 25)(rng);
    const int cols = std::uniform_int_distribution<int>(1, 25)(rng);
    // One random cluster (not necessarily connected: any cell set is a valid cluster).
    std::bernoulli_distribution occupied(std::uniform_real_distribution<double>(0.05, 0.8)(rng));
    std::vector<std::int32_t> labels(static_cast<std::size_t>(rows * cols), -1);
    for (auto& l : labels) {
      l = occupied(rng) ? 0 : -1;
    }
    labels[static_cast<std::size_t>(rng() % labels.size())] = 0;
    const double res = 0.05;
    const auto ellipses = hexguide::cluster_ellipses(labels.data(), rows, cols, -3.0, 4.0, res);
    ASSERT_EQ(ellipses.size(), 1U);
    expect_valid(ellipses[0]);
    EXPECT_LE(worst_level(ellipses[0], corners_of(labels, cols, 0, -3.0, 4.0, res)), 1.0 + 1e-9);
#ifdef HEXGUIDE_HAVE_CGAL
    // CGAL on the corners in cell units (exact integers), scaled to the world.
    const double reference = cgal_area(corners_of(labels, cols, 0, 0.0, 0.0, 1.0)) * res * res;
    EXPECT_NEAR(area(ellipses[0]) / reference, 1.0, 1e-6) << "trial " << trial;
#endif
  }
#ifndef HEXGUIDE_HAVE_CGAL
  GTEST_SKIP() << "CGAL not installed: containment checked, minimality not";
#endif
}

TEST(BoundingEllipse, RandomPointSetsMatchCgal) {
  std::mt19937 rng(8);
  for (int trial = 0; trial < 60; ++trial) {
    const int n = std::uniform_int_distribution<int>(3, 120)(rng);
    std::vector<Eigen::Vector2d> points;
    std::uniform_int_distribution<int> coord(-1000, 1000);
    const int squash = std::uniform_int_distribution<int>(1, 40)(rng);
    for (int i = 0; i < n; ++i) {
      points.emplace_back(coord(rng), coord(rng) / squash);
    }
    hexguide::Ellipse e;
    try {
      e = hexguide::min_bounding_ellipse(points);
    } catch (const std::invalid_argument&) {
      continue;  // collinear draw (possible for tiny n)
    }
    expect_valid(e);
    EXPECT_LE(worst_level(e, points), 1.0 + 1e-9);
#ifdef HEXGUIDE_HAVE_CGAL
    EXPECT_NEAR(area(e) / cgal_area(points), 1.0, 1e-6) << "trial " << trial;
#endif
  }
#ifndef HEXGUIDE_HAVE_CGAL
  GTEST_SKIP() << "CGAL not installed: containment checked, minimality not";
#endif
}

TEST(BoundingEllipse, SlenderPointSetsStayContainedAndMatchCgal) {
  // Integer points within `spread` of a line 2e6 long: axis ratios down to ~1e-5.
  std::mt19937 rng(5);
  for (const int spread : {1000, 100, 10}) {
    for (int trial = 0; trial < 10; ++trial) {
      std::uniform_int_distribution<int> along(-1000000, 1000000);
      std::uniform_int_distribution<int> across(-spread, spread);
      std::vector<Eigen::Vector2d> points;
      for (int i = 0; i < 40; ++i) {
        const int x = along(rng);
        points.emplace_back(x, std::round(0.3 * x) + across(rng));
      }
      const auto e = hexguide::min_bounding_ellipse(points);
      expect_valid(e);
      EXPECT_LE(worst_level(e, points), 1.0 + 1e-9) << "spread " << spread;
#ifdef HEXGUIDE_HAVE_CGAL
      EXPECT_NEAR(area(e) / cgal_area(points), 1.0, 1e-5) << "spread " << spread;
#endif
    }
  }
}

TEST(BoundingEllipse, RejectsDegenerateAndInvalidInput) {
  EXPECT_THROW(hexguide::min_bounding_ellipse(std::vector<Eigen::Vector2d>{}),
               std::invalid_argument);
  EXPECT_THROW(hexguide::min_bounding_ellipse({Eigen::Vector2d(1, 2)}), std::invalid_argument);
  EXPECT_THROW(hexguide::min_bounding_ellipse(
                   {Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 1), Eigen::Vector2d(3, 3)}),
               std::invalid_argument);
  EXPECT_THROW(hexguide::min_bounding_ellipse(
                   {Eigen::Vector2d(0, 0), Eigen::Vector2d(1, NAN), Eigen::Vector2d(0, 1)}),
               std::invalid_argument);
  const std::vector<std::int32_t> gap = {0, 2};
  EXPECT_THROW(hexguide::cluster_ellipses(gap.data(), 1, 2, 0, 0, 1), std::invalid_argument);
  const std::vector<std::int32_t> negative = {0, -3};
  EXPECT_THROW(hexguide::cluster_ellipses(negative.data(), 1, 2, 0, 0, 1), std::invalid_argument);
  const std::vector<std::int32_t> fine = {0, -1};
  EXPECT_THROW(hexguide::cluster_ellipses(fine.data(), 1, 2, 0, 0, 0.0), std::invalid_argument);
  EXPECT_THROW(hexguide::cluster_ellipses(fine.data(), 1, 2, NAN, 0, 1.0), std::invalid_argument);
  EXPECT_TRUE(hexguide::cluster_ellipses(nullptr, 0, 0, 0, 0, 1.0).empty());
}

}  // namespace

TEST(WrapHalfTurn, LandsInTheContractRangeAHalfTurnMultipleAway) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> angle(-1e4, 1e4);
  for (int i = 0; i < 2000; ++i) {
    const double a = angle(rng);
    const double w = hexguide::wrap_half_turn(a);
    ASSERT_GT(w, -kPi / 2) << a;
    ASSERT_LE(w, kPi / 2) << a;
    const double turns = (a - w) / kPi;
    ASSERT_NEAR(turns, std::round(turns), 1e-9 * (1.0 + std::abs(turns))) << a;
    // Independent reference: the same direction of an undirected axis.
    ASSERT_NEAR(std::sin(2.0 * w), std::sin(2.0 * a), 1e-9) << a;
    ASSERT_NEAR(std::cos(2.0 * w), std::cos(2.0 * a), 1e-9) << a;
  }
  EXPECT_DOUBLE_EQ(hexguide::wrap_half_turn(-kPi / 2), kPi / 2);
  EXPECT_DOUBLE_EQ(hexguide::wrap_half_turn(kPi / 2), kPi / 2);
  EXPECT_DOUBLE_EQ(hexguide::wrap_half_turn(0.25), 0.25);
  EXPECT_NEAR(hexguide::wrap_half_turn(3 * kPi - 0.25), -0.25, 1e-12);
  // Bounded in time and in range for a huge angle, where adding pi changes nothing.
  const double huge = hexguide::wrap_half_turn(1e300);
  EXPECT_GT(huge, -kPi / 2);
  EXPECT_LE(huge, kPi / 2);
}

TEST(BoundingEllipse, OverflowIsRefusedNotReturnedAsInfinity) {
  const std::vector<Eigen::Vector2d> wide = {{-1e308, -1e308}, {1e308, -1e308}, {0.0, 1e308}};
  EXPECT_THROW(hexguide::min_bounding_ellipse(wide), std::invalid_argument);
  const std::vector<Eigen::Vector2d> box = {
      {-1e308, -1e308}, {1e308, -1e308}, {1e308, 1e308}, {-1e308, 1e308}};
  EXPECT_THROW(hexguide::min_bounding_ellipse(box), std::invalid_argument);
  const std::vector<std::int32_t> labels(9, 0);
  EXPECT_THROW(hexguide::cluster_ellipses(labels.data(), 3, 3, 0.0, 0.0, 1e308),
               std::invalid_argument);
  // Just inside the range the result is finite and still contains the points.
  const std::vector<Eigen::Vector2d> large = {{-1e306, -1e306}, {1e306, -1e306}, {0.0, 1e306}};
  const hexguide::Ellipse e = hexguide::min_bounding_ellipse(large);
  EXPECT_TRUE(std::isfinite(e.a) && std::isfinite(e.b) && e.b > 0.0);
  for (const auto& p : large) {
    EXPECT_LE(hexguide::ellipse_level(e, p.x(), p.y()), 1.0);
  }
}
