#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <queue>
#include <random>
#include <stdexcept>
#include <thread>
#include <vector>

#include "hexguide/route_astar.hpp"

namespace {

using hexguide::AstarResult;
using hexguide::GridCell;

// Independent reference: Dijkstra over the same moves, written the plainest way.
double dijkstra(const std::vector<std::uint8_t>& free, int rows, int cols, GridCell s, GridCell g) {
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> dist(static_cast<std::size_t>(rows * cols), inf);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
  const auto at = [&](int y, int x) { return free[static_cast<std::size_t>(y * cols + x)] != 0; };
  dist[static_cast<std::size_t>(s.iy * cols + s.ix)] = 0.0;
  queue.push({0.0, static_cast<int>(s.iy * cols + s.ix)});
  while (!queue.empty()) {
    const auto [d, i] = queue.top();
    queue.pop();
    if (d > dist[static_cast<std::size_t>(i)]) continue;
    const int y = i / cols;
    const int x = i % cols;
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        const int ny = y + dy;
        const int nx = x + dx;
        if ((dy == 0 && dx == 0) || ny < 0 || ny >= rows || nx < 0 || nx >= cols) continue;
        if (!at(ny, nx)) continue;
        if (dy != 0 && dx != 0 && !(at(y, nx) && at(ny, x))) continue;
        const double nd = d + ((dy != 0 && dx != 0) ? std::sqrt(2.0) : 1.0);
        const auto j = static_cast<std::size_t>(ny * cols + nx);
        if (nd < dist[j]) {
          dist[j] = nd;
          queue.push({nd, static_cast<int>(j)});
        }
      }
    }
  }
  return dist[static_cast<std::size_t>(g.iy * cols + g.ix)];
}

void expect_valid_path(const AstarResult& r, const std::vector<std::uint8_t>& free, int cols,
                       GridCell s, GridCell g) {
  ASSERT_FALSE(r.cells.empty());
  EXPECT_EQ(r.cells.front().iy, s.iy);
  EXPECT_EQ(r.cells.front().ix, s.ix);
  EXPECT_EQ(r.cells.back().iy, g.iy);
  EXPECT_EQ(r.cells.back().ix, g.ix);
  double length = 0.0;
  for (std::size_t k = 0; k < r.cells.size(); ++k) {
    const GridCell c = r.cells[k];
    EXPECT_NE(free[static_cast<std::size_t>(c.iy * cols + c.ix)], 0);
    if (k == 0) continue;
    const GridCell p = r.cells[k - 1];
    const auto dy = c.iy - p.iy;
    const auto dx = c.ix - p.ix;
    ASSERT_LE(std::abs(dy), 1);
    ASSERT_LE(std::abs(dx), 1);
    if (dy != 0 && dx != 0) {  // never through a corner
      EXPECT_NE(free[static_cast<std::size_t>(p.iy * cols + c.ix)], 0);
      EXPECT_NE(free[static_cast<std::size_t>(c.iy * cols + p.ix)], 0);
    }
    length += (dy != 0 && dx != 0) ? std::sqrt(2.0) : 1.0;
  }
  EXPECT_NEAR(length, r.cost, 1e-9 * std::max(1.0, r.cost));
}

TEST(RouteAstar, BothSearchesEqualDijkstraOnRandomGrids) {
  std::mt19937 rng(7);
  int reachable = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const int rows = 1 + static_cast<int>(rng() % 30);
    const int cols = 1 + static_cast<int>(rng() % 30);
    const double density = (rng() % 50) / 100.0;
    std::vector<std::uint8_t> free(static_cast<std::size_t>(rows * cols));
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (auto& c : free) c = u(rng) >= density ? 1 : 0;
    std::vector<GridCell> open_cells;
    for (int i = 0; i < rows * cols; ++i) {
      if (free[static_cast<std::size_t>(i)] != 0) open_cells.push_back({i / cols, i % cols});
    }
    if (open_cells.empty()) continue;
    const GridCell s = open_cells[rng() % open_cells.size()];
    const GridCell g = open_cells[rng() % open_cells.size()];
    const double reference = dijkstra(free, rows, cols, s, g);
    for (const auto& search : {hexguide::astar_grid, hexguide::jump_point_search}) {
      const AstarResult r = search(free.data(), rows, cols, s, g);
      if (std::isinf(reference)) {
        EXPECT_FALSE(r.found);
        EXPECT_FALSE(hexguide::grid_connected(free.data(), rows, cols, s, g));
        continue;
      }
      ++reachable;
      ASSERT_TRUE(r.found);
      EXPECT_NEAR(r.cost, reference, 1e-12 * std::max(1.0, reference));
      expect_valid_path(r, free, cols, s, g);
    }
  }
  EXPECT_GT(reachable, 300);
}

TEST(RouteAstar, RefusesBadArguments) {
  std::vector<std::uint8_t> free = {1, 1, 0, 1};
  EXPECT_THROW(hexguide::astar_grid(free.data(), 2, 2, {0, 0}, {1, 0}), std::invalid_argument);
  EXPECT_THROW(hexguide::astar_grid(free.data(), 2, 2, {0, 0}, {2, 0}), std::invalid_argument);
  EXPECT_THROW(hexguide::jump_point_search(nullptr, 2, 2, {0, 0}, {0, 1}), std::invalid_argument);
  EXPECT_THROW(hexguide::astar_grid(free.data(), 0, 2, {0, 0}, {0, 1}), std::invalid_argument);
  EXPECT_THROW(hexguide::astar_grid(free.data(), hexguide::kAstarMaxCells, 2, {0, 0}, {0, 1}),
               std::invalid_argument);
}

TEST(RouteAstar, DiagonalThroughACornerIsNotAMove) {
  // 1 0
  // 0 1: the two free cells touch only at a corner
  std::vector<std::uint8_t> free = {1, 0, 0, 1};
  EXPECT_FALSE(hexguide::jump_point_search(free.data(), 2, 2, {0, 0}, {1, 1}).found);
  EXPECT_FALSE(hexguide::astar_grid(free.data(), 2, 2, {0, 0}, {1, 1}).found);
}

// The searches share nothing but their read-only input: run them in threads at once (the
// ThreadSanitizer run of `make sanitize` checks this) and compare with one thread.
TEST(RouteAstar, ConcurrentSearchesOnOneGridAgree) {
  const int n = 300;
  std::vector<std::uint8_t> free(static_cast<std::size_t>(n * n), 1);
  for (int y = 20; y < n - 20; y += 40) {
    for (int x = 0; x < n - 30; ++x) free[static_cast<std::size_t>(y * n + x)] = 0;
  }
  const GridCell s{0, 0};
  const GridCell g{n - 1, n - 1};
  const double expected = hexguide::jump_point_search(free.data(), n, n, s, g).cost;
  std::vector<double> costs(4, 0.0);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      const auto search = t % 2 == 0 ? hexguide::jump_point_search : hexguide::astar_grid;
      costs[static_cast<std::size_t>(t)] = search(free.data(), n, n, s, g).cost;
    });
  }
  for (auto& t : threads) t.join();
  for (double c : costs) EXPECT_NEAR(c, expected, 1e-9 * expected);
}

}  // namespace
