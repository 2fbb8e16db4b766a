#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "hexguide/ellipse_distance.hpp"
#include "hexguide/obstacle_cover.hpp"

namespace hexguide {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct Grid {
  std::ptrdiff_t rows;
  std::ptrdiff_t cols;
  std::vector<std::int32_t> labels;
  std::vector<std::int32_t> cells;
  Grid(std::ptrdiff_t r, std::ptrdiff_t c) : rows(r), cols(c), labels(r * c, -1) {}
  void set(std::ptrdiff_t y, std::ptrdiff_t x, std::int32_t label) {
    labels[y * cols + x] = label;
    cells.push_back(static_cast<std::int32_t>(y * cols + x));
  }
};

bool inside(const Ellipse& e, double x, double y) { return ellipse_level(e, x, y) <= 1.0 + 1e-9; }

// Every corner of every cell lies in an ellipse of its own cluster.
void expect_covered(const Grid& g, const std::vector<CoveredEllipse>& out, double res) {
  for (const std::int32_t cell : g.cells) {
    const std::int32_t label = g.labels[cell];
    const double x0 = (cell % g.cols) * res;
    const double y0 = (cell / g.cols) * res;
    for (const auto& [dx, dy] : {std::pair{0.0, 0.0}, {res, 0.0}, {0.0, res}, {res, res}}) {
      bool found = false;
      for (const auto& c : out) {
        found = found || (c.cluster == label && inside(c.ellipse, x0 + dx, y0 + dy));
      }
      EXPECT_TRUE(found) << "cell " << cell;
    }
  }
}

TEST(ObstacleCover, LShapedWallLeavesItsInnerCornerFree) {
  // Two 4 m legs of 0.1 m cells meeting at a corner: one ellipse would cover the corner.
  const double res = 0.1;
  Grid g(60, 60);
  for (int k = 0; k < 40; ++k) {
    g.set(10, 10 + k, 0);
    g.set(10 + k, 10, 0);
  }
  CoverOptions options;
  CoverStats stats;
  const auto out = cover_clusters(g.labels.data(), g.rows, g.cols, g.cells.data(), g.cells.size(),
                                  0.0, 0.0, res, options, &stats);
  expect_covered(g, out, res);
  EXPECT_GE(out.size(), 2u);  // one per leg at least
  EXPECT_EQ(stats.over_ratio, 0);
  // The inner corner: the square 0.5 m .. 3 m inside both legs.
  int covered = 0;
  int total = 0;
  for (double y = 1.7; y < 4.5; y += 0.05) {
    for (double x = 1.7; x < 4.5; x += 0.05) {
      ++total;
      for (const auto& c : out) {
        if (inside(c.ellipse, x, y)) {
          ++covered;
          break;
        }
      }
    }
  }
  EXPECT_LT(covered, total / 20);
  // Every ellipse's area is within the stated factor of its own cells'.
  for (const auto& c : out) {
    EXPECT_LE(kPi * c.ellipse.a * c.ellipse.b, options.max_area_ratio * c.cells * res * res);
  }
}

TEST(ObstacleCover, NoEllipseReachesTheFootprint) {
  // A ring of cells around the robot at 0.5 m: one ellipse would hold the robot inside.
  const double res = 0.05;
  Grid g(60, 60);
  for (int k = 0; k < 400; ++k) {
    const double a = 2.0 * kPi * k / 400;
    const auto x = static_cast<std::ptrdiff_t>(std::floor((1.5 + 0.5 * std::cos(a)) / res));
    const auto y = static_cast<std::ptrdiff_t>(std::floor((1.5 + 0.5 * std::sin(a)) / res));
    if (g.labels[y * g.cols + x] < 0) {
      g.set(y, x, 0);
    }
  }
  CoverOptions options;
  options.max_area_ratio = 1e9;  // only the footprint forces splits
  options.max_ellipses = 4;      // and it is obeyed beyond the cap
  options.footprint_x = 1.5;
  options.footprint_y = 1.5;
  options.footprint_radius = 0.3;
  CoverStats stats;
  const auto out = cover_clusters(g.labels.data(), g.rows, g.cols, g.cells.data(), g.cells.size(),
                                  0.0, 0.0, res, options, &stats);
  EXPECT_GT(stats.footprint_splits, 0);
  EXPECT_LE(out.size(), 4u);
  for (const auto& c : out) {
    const EllipseDistance d = ellipse_distance(1.5, 1.5, c.ellipse.cx, c.ellipse.cy, c.ellipse.a,
                                               c.ellipse.b, c.ellipse.theta);
    EXPECT_GE(d.distance, 0.3);
  }
}

TEST(ObstacleCover, TheCapKeepsTheNearestAndIsReported) {
  const double res = 0.1;
  Grid g(100, 100);
  // 20 separate single-cell clusters at increasing distance from the corner (0, 0).
  for (int k = 0; k < 20; ++k) {
    g.set(5 * k + 2, 5 * k + 2, k);
  }
  CoverOptions options;
  options.max_ellipses = 5;
  CoverStats stats;
  const auto out = cover_clusters(g.labels.data(), g.rows, g.cols, g.cells.data(), g.cells.size(),
                                  0.0, 0.0, res, options, &stats);
  ASSERT_EQ(out.size(), 5u);
  EXPECT_TRUE(stats.cap_reached);
  EXPECT_EQ(stats.dropped, 15);
  for (int k = 0; k < 5; ++k) {
    EXPECT_EQ(out[static_cast<std::size_t>(k)].cluster, k);
  }
}

TEST(ObstacleCover, AStraightBarIsSplitUntilEachPieceFitsTheRatio) {
  const double res = 0.05;
  Grid g(10, 200);
  for (int k = 0; k < 160; ++k) {
    g.set(4, 20 + k, 0);
    g.set(5, 20 + k, 0);
  }
  CoverOptions options;
  options.max_area_ratio = 2.0;
  CoverStats stats;
  const auto out = cover_clusters(g.labels.data(), g.rows, g.cols, g.cells.data(), g.cells.size(),
                                  0.0, 0.0, res, options, &stats);
  expect_covered(g, out, res);
  // A 2-cell-thick bar's ellipse has pi/2 of its cells' area whatever its length: no split.
  EXPECT_EQ(out.size(), 1u);
  EXPECT_NEAR(kPi * out[0].ellipse.a * out[0].ellipse.b / (320 * res * res), kPi / 2, 1e-6);
}

TEST(ObstacleCover, APersonsShellStaysOneEllipse) {
  // The half circle of returns a person of 0.3 m radius gives, in 5 cm cells: its ellipse has
  // 4.6 times its cells' area, so the area rule alone would cut it in two, and whether it does
  // would change from scan to scan with how much of the body is in view.
  const double res = 0.05;
  Grid g(60, 60);
  std::vector<bool> seen(60 * 60, false);
  for (int i = 0; i < 400; ++i) {
    const double t = -kPi / 2 + kPi * i / 399.0;
    const auto x = static_cast<std::ptrdiff_t>((1.5 + 0.3 * std::cos(t)) / res);
    const auto y = static_cast<std::ptrdiff_t>((1.5 + 0.3 * std::sin(t)) / res);
    if (!seen[y * 60 + x]) {
      seen[y * 60 + x] = true;
      g.set(y, x, 0);
    }
  }
  CoverOptions options;
  CoverStats stats;
  auto out = cover_clusters(g.labels.data(), g.rows, g.cols, g.cells.data(), g.cells.size(), 0.0,
                            0.0, res, options, &stats);
  expect_covered(g, out, res);
  ASSERT_EQ(out.size(), 1u);
  const double area = kPi * out[0].ellipse.a * out[0].ellipse.b;
  EXPECT_GT(area, options.max_area_ratio * static_cast<double>(g.cells.size()) * res * res);
  EXPECT_LE(2.0 * std::max(out[0].ellipse.a, out[0].ellipse.b), options.min_split_length);
  EXPECT_EQ(stats.over_ratio, 0);
  options.min_split_length = 0.0;
  out = cover_clusters(g.labels.data(), g.rows, g.cols, g.cells.data(), g.cells.size(), 0.0, 0.0,
                       res, options, &stats);
  expect_covered(g, out, res);
  EXPECT_EQ(out.size(), 2u);
  // The footprint still splits it.
  options = CoverOptions{};
  options.footprint_x = 1.5;
  options.footprint_y = 1.5;
  options.footprint_radius = 0.2;
  out = cover_clusters(g.labels.data(), g.rows, g.cols, g.cells.data(), g.cells.size(), 0.0, 0.0,
                       res, options, &stats);
  expect_covered(g, out, res);
  EXPECT_GE(out.size(), 2u);
  for (const auto& c : out) {
    const Ellipse& e = c.ellipse;
    EXPECT_GE(ellipse_distance(1.5, 1.5, e.cx, e.cy, e.a, e.b, e.theta).distance, 0.2);
  }
}

TEST(ObstacleCover, RejectsBadOptions) {
  Grid g(3, 3);
  g.set(1, 1, 0);
  CoverOptions options;
  options.max_ellipses = 0;
  EXPECT_THROW(cover_clusters(g.labels.data(), 3, 3, g.cells.data(), 1, 0, 0, 0.1, options),
               std::invalid_argument);
  options = CoverOptions{};
  options.max_area_ratio = 0.0;
  EXPECT_THROW(cover_clusters(g.labels.data(), 3, 3, g.cells.data(), 1, 0, 0, 0.1, options),
               std::invalid_argument);
  options = CoverOptions{};
  options.min_split_length = -1.0;
  EXPECT_THROW(cover_clusters(g.labels.data(), 3, 3, g.cells.data(), 1, 0, 0, 0.1, options),
               std::invalid_argument);
  options = CoverOptions{};
  std::vector<std::int32_t> bad = {9};
  EXPECT_THROW(cover_clusters(g.labels.data(), 3, 3, bad.data(), 1, 0, 0, 0.1, options),
               std::invalid_argument);
}

}  // namespace
}  // namespace hexguide
