#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "hexguide/detour_grid.hpp"
#include "hexguide/ellipse_distance.hpp"

namespace {

using hexguide::DetourGrid;

// Every cell against every ellipse by the exact distance, with no window and no bounds.
std::vector<std::uint8_t> brute_force(const DetourGrid& g, const std::vector<double>& ellipses,
                                      double limit, std::vector<double>* nearest) {
  const std::int64_t side = 2 * g.n + 1;
  std::vector<std::uint8_t> out(static_cast<std::size_t>(side * side), 0);
  nearest->assign(out.size(), 1e300);
  const double ux = std::cos(g.heading), uy = std::sin(g.heading);
  for (std::int64_t j = 0; j < side; ++j) {
    for (std::int64_t i = 0; i < side; ++i) {
      const double t = static_cast<double>(i) * g.spacing;
      const double off = static_cast<double>(j - g.n) * g.spacing;
      const double px = g.x + t * ux - off * uy, py = g.y + t * uy + off * ux;
      for (std::size_t k = 0; k < ellipses.size(); k += 5) {
        const double d =
            hexguide::ellipse_distance(px, py, ellipses[k], ellipses[k + 1], ellipses[k + 2],
                                       ellipses[k + 3], ellipses[k + 4])
                .distance;
        const auto at = static_cast<std::size_t>(j * side + i);
        (*nearest)[at] = std::min((*nearest)[at], d);
        out[at] = out[at] || d < limit;
      }
    }
  }
  return out;
}

TEST(DetourGrid, EqualsEveryCellAgainstEveryEllipse) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> pos(-4.0, 6.0), axis(0.02, 3.0), angle(-4.0, 4.0);
  std::uniform_real_distribution<double> lim(-0.3, 0.8);
  std::uniform_int_distribution<int> count(1, 6);
  for (int trial = 0; trial < 200; ++trial) {
    const DetourGrid g{pos(rng) * 0.1, pos(rng) * 0.1, angle(rng), trial % 2 ? 0.1 : 0.07, 18};
    std::vector<double> ellipses;
    for (int k = count(rng); k > 0; --k) {
      ellipses.insert(ellipses.end(), {pos(rng), pos(rng), axis(rng), axis(rng), angle(rng)});
    }
    const double limit = lim(rng);
    std::vector<double> nearest;
    const auto expected = brute_force(g, ellipses, limit, &nearest);
    std::vector<std::uint8_t> got(expected.size(), 0);
    hexguide::detour_blocked_cells(
        g, ellipses.data(), static_cast<std::int64_t>(ellipses.size() / 5), limit, got.data());
    for (std::size_t c = 0; c < got.size(); ++c) {
      if (std::abs(nearest[c] - limit) < 1e-9) {
        continue;  // a cell on the limit itself may go either way
      }
      ASSERT_EQ(got[c], expected[c])
          << "trial " << trial << " cell " << c << " nearest " << nearest[c] << " limit " << limit;
    }
  }
}

TEST(DetourGrid, ATinyLimitStillBlocksTheInside) {
  // a limit whose square underflows: every cell inside the circle is nearer than it
  const DetourGrid g{0.4, -0.3, 0.0, 0.05, 20};
  const std::vector<double> circle{0.0, 0.0, 1.0, 1.0, 0.0};
  std::vector<double> nearest;
  const auto expected = brute_force(g, circle, 1e-162, &nearest);
  std::vector<std::uint8_t> got(expected.size(), 0);
  hexguide::detour_blocked_cells(g, circle.data(), 1, 1e-162, got.data());
  int inside = 0;
  for (std::size_t c = 0; c < got.size(); ++c) {
    // cells on the circle itself (0.8, -0.6), ... may go either way
    if (std::abs(nearest[c]) > 1e-9) {
      ASSERT_EQ(got[c], expected[c]) << "cell " << c;
      inside += got[c];
    }
  }
  EXPECT_GT(inside, 300);
  EXPECT_EQ(got[static_cast<std::size_t>(20 * 41)], 1);  // the robot's own cell, inside
}

TEST(DetourGrid, LeavesCellsAlreadyMarkedAndWritesNothingWithoutEllipses) {
  const DetourGrid g{0.0, 0.0, 0.3, 0.1, 4};
  std::vector<std::uint8_t> cells(81, 0);
  cells[5] = 1;
  hexguide::detour_blocked_cells(g, nullptr, 0, 0.5, cells.data());
  for (std::size_t c = 0; c < cells.size(); ++c) {
    EXPECT_EQ(cells[c], c == 5 ? 1 : 0);
  }
}

}  // namespace
