#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <deque>
#include <random>
#include <stdexcept>
#include <vector>

#include "hexguide/grid_dbscan.hpp"

namespace {

struct Reference {
  std::vector<std::int32_t> labels;
  std::vector<std::uint8_t> core;
};

// Textbook DBSCAN (Ester et al.) over the occupied cells in row-major order, with the Chebyshev
// metric on cell indices and brute-force neighbourhoods: clusters are expanded one after
// another, so a border cell keeps the first cluster that reaches it.
Reference textbook_dbscan(const std::vector<std::uint8_t>& grid, int rows, int cols, int k,
                          int min_pts) {
  std::vector<int> ys;
  std::vector<int> xs;
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < cols; ++x) {
      if (grid[static_cast<std::size_t>(y * cols + x)] != 0) {
        ys.push_back(y);
        xs.push_back(x);
      }
    }
  }
  const std::size_t n = ys.size();
  std::vector<std::vector<std::size_t>> neighbours(n);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < n; ++j) {
      if (std::max(std::abs(ys[i] - ys[j]), std::abs(xs[i] - xs[j])) <= k) {
        neighbours[i].push_back(j);
      }
    }
  }
  std::vector<int> label(n, -1);
  std::vector<bool> is_core(n);
  for (std::size_t i = 0; i < n; ++i) {
    is_core[i] = static_cast<int>(neighbours[i].size()) >= min_pts;
  }
  int next = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (label[i] >= 0 || !is_core[i]) {
      continue;
    }
    std::deque<std::size_t> queue{i};
    label[i] = next;
    while (!queue.empty()) {
      const std::size_t q = queue.front();
      queue.pop_front();
      if (!is_core[q]) {
        continue;
      }
      for (const std::size_t p : neighbours[q]) {
        if (label[p] < 0) {
          label[p] = next;
          queue.push_back(p);
        }
      }
    }
    ++next;
  }
  Reference ref{std::vector<std::int32_t>(grid.size(), -1), std::vector<std::uint8_t>(grid.size())};
  for (std::size_t i = 0; i < n; ++i) {
    const auto cell = static_cast<std::size_t>(ys[i] * cols + xs[i]);
    ref.labels[cell] = label[i];
    ref.core[cell] = is_core[i] ? 1 : 0;
  }
  return ref;
}

std::vector<std::uint8_t> random_grid(std::mt19937& rng, int rows, int cols, double density) {
  std::bernoulli_distribution occupied(density);
  std::vector<std::uint8_t> grid(static_cast<std::size_t>(rows * cols));
  for (auto& cell : grid) {
    cell = occupied(rng) ? 1 : 0;
  }
  return grid;
}

TEST(GridDbscan, EqualsTextbookDbscanOnRandomGrids) {
  std::mt19937 rng(7);
  hexguide::GridDbscan clusterer;
  for (int trial = 0; trial < 300; ++trial) {
    const int rows = std::uniform_int_distribution<int>(1, 30)(rng);
    const int cols = std::uniform_int_distribution<int>(1, 30)(rng);
    const double density = std::uniform_real_distribution<double>(0.0, 1.0)(rng);
    const int k = std::uniform_int_distribution<int>(1, 4)(rng);
    const int min_pts = std::uniform_int_distribution<int>(1, 12)(rng);
    const auto grid = random_grid(rng, rows, cols, density);
    clusterer.set_parameters(k, min_pts);
    std::vector<std::int32_t> labels(grid.size(), 7);
    std::vector<std::uint8_t> core(grid.size(), 7);
    const auto stats = clusterer.run(grid.data(), rows, cols, labels.data(), -1, core.data());
    const auto ref = textbook_dbscan(grid, rows, cols, k, min_pts);
    ASSERT_EQ(labels, ref.labels) << "trial " << trial << " k=" << k << " min_pts=" << min_pts;
    ASSERT_EQ(core, ref.core) << "trial " << trial;
    const auto max_label =
        grid.empty() ? -1 : *std::max_element(ref.labels.begin(), ref.labels.end());
    EXPECT_EQ(stats.num_clusters, max_label + 1);
    const auto n_core = std::count(ref.core.begin(), ref.core.end(), 1);
    const auto n_occupied = std::count(grid.begin(), grid.end(), 1);
    const auto n_labelled =
        std::count_if(ref.labels.begin(), ref.labels.end(), [](int l) { return l >= 0; });
    EXPECT_EQ(stats.num_core, n_core);
    EXPECT_EQ(stats.num_border, n_labelled - n_core);
    EXPECT_EQ(stats.num_noise, n_occupied - n_labelled);
  }
}

TEST(GridDbscan, WideReachUsesRunningSumsAndWideCounts) {
  std::mt19937 rng(3);
  // Reach 11 (> the tap-sum limit), and reach 150 (window > 65535 cells: 32-bit counts).
  for (const int k : {11, 150}) {
    const int rows = 40;
    const int cols = 160;
    const auto grid = random_grid(rng, rows, cols, 0.03);
    std::vector<std::int32_t> labels(grid.size());
    hexguide::grid_dbscan(grid.data(), rows, cols, k, 6, labels.data());
    EXPECT_EQ(labels, textbook_dbscan(grid, rows, cols, k, 6).labels) << "k=" << k;
  }
}

TEST(GridDbscan, RowStrideReadsASubGrid) {
  std::mt19937 rng(5);
  const int rows = 25;
  const int cols = 31;
  const int stride = 40;
  const auto big = random_grid(rng, rows, stride, 0.4);
  std::vector<std::uint8_t> packed(static_cast<std::size_t>(rows * cols));
  for (int y = 0; y < rows; ++y) {
    std::copy_n(big.begin() + y * stride, cols, packed.begin() + y * cols);
  }
  hexguide::GridDbscan clusterer(2, 5);
  std::vector<std::int32_t> strided(packed.size());
  std::vector<std::int32_t> contiguous(packed.size());
  clusterer.run(big.data(), rows, cols, strided.data(), stride);
  clusterer.run(packed.data(), rows, cols, contiguous.data());
  EXPECT_EQ(strided, contiguous);
  EXPECT_EQ(contiguous, textbook_dbscan(packed, rows, cols, 2, 5).labels);
}

TEST(GridDbscan, AnyNonZeroByteIsOccupied) {
  const std::vector<std::uint8_t> ones = {1, 1, 0, 0, 1, 1, 0, 0, 1};
  const std::vector<std::uint8_t> bytes = {255, 7, 0, 0, 128, 1, 0, 0, 42};
  std::vector<std::int32_t> a(9);
  std::vector<std::int32_t> b(9);
  hexguide::grid_dbscan(ones.data(), 3, 3, 1, 2, a.data());
  hexguide::grid_dbscan(bytes.data(), 3, 3, 1, 2, b.data());
  EXPECT_EQ(a, b);
  EXPECT_EQ(a, (std::vector<std::int32_t>{0, 0, -1, -1, 0, 0, -1, -1, 0}));
}

TEST(GridDbscan, CheckerboardIsOneClusterForK1AndNoiseForIsolatedCells) {
  const int n = 9;
  std::vector<std::uint8_t> board(n * n);
  for (int y = 0; y < n; ++y) {
    for (int x = 0; x < n; ++x) {
      board[static_cast<std::size_t>(y * n + x)] = (x + y) % 2 == 0 ? 1 : 0;
    }
  }
  std::vector<std::int32_t> labels(board.size());
  // Diagonal neighbours are within reach: one cluster.
  const auto stats = hexguide::grid_dbscan(board.data(), n, n, 1, 1, labels.data());
  EXPECT_EQ(stats.num_clusters, 1);
  // A 3x3 block holds at most five occupied cells (the centre and its diagonals), so with
  // min_pts = 6 there is no core cell and every occupied cell is noise.
  const auto strict = hexguide::grid_dbscan(board.data(), n, n, 1, 6, labels.data());
  EXPECT_EQ(strict.num_clusters, 0);
  EXPECT_EQ(strict.num_noise, (n * n + 1) / 2);
}

TEST(GridDbscan, WorkspaceReuseAcrossShapes) {
  std::mt19937 rng(11);
  hexguide::GridDbscan clusterer(1, 3);
  for (const auto& shape : {std::pair<int, int>{60, 50}, {3, 2}, {1, 90}, {90, 1}, {60, 50}}) {
    const auto grid = random_grid(rng, shape.first, shape.second, 0.35);
    std::vector<std::int32_t> labels(grid.size());
    clusterer.run(grid.data(), shape.first, shape.second, labels.data());
    EXPECT_EQ(labels, textbook_dbscan(grid, shape.first, shape.second, 1, 3).labels);
  }
}

TEST(GridDbscan, AdoptedNoiseJoinsTheNearestClusterWithinReachOrStartsOne) {
  // A 6 x 12 grid: cluster 0 at (2, 0) and (2, 1), cluster 1 at (2, 6) and (2, 7) (row, col).
  constexpr std::ptrdiff_t rows = 6;
  constexpr std::ptrdiff_t cols = 12;
  std::vector<std::int32_t> labels(rows * cols, -1);
  auto at = [&](std::ptrdiff_t r, std::ptrdiff_t c) {
    return static_cast<std::int32_t>(r * cols + c);
  };
  labels[at(2, 0)] = labels[at(2, 1)] = 0;
  labels[at(2, 6)] = labels[at(2, 7)] = 1;
  // In turn, with a reach of 2 cells: (2, 3) has only cluster 0 within reach; (3, 5) has
  // cluster 1's (2, 6) at sqrt(2) and the just adopted (2, 3) at sqrt(5); (2, 10) has none, so it
  // starts cluster 2, which (3, 11) then joins; (5, 0) is three rows from cluster 0 and starts
  // cluster 3.
  const std::vector<std::int32_t> listed = {at(2, 3), at(3, 5), at(2, 10), at(3, 11), at(5, 0)};
  const std::int32_t clusters =
      hexguide::adopt_noise(labels.data(), rows, cols, listed.data(), listed.size(), 2, 2);
  EXPECT_EQ(labels[at(3, 5)], 1);
  EXPECT_EQ(labels[at(2, 3)], 0);
  EXPECT_EQ(labels[at(2, 10)], 2);
  EXPECT_EQ(labels[at(3, 11)], 2);
  EXPECT_EQ(labels[at(5, 0)], 3);
  EXPECT_EQ(clusters, 4);
  EXPECT_EQ(labels[at(0, 0)], -1);  // unlisted cells stay noise
  // The nearest labelled cell wins over a lower label farther away; equal distances go to the
  // lower label. (0, 5): cluster 1's (2, 6) at sqrt(5), cluster 0's (2, 3) at sqrt(8).
  // (4, 5): (3, 5) of cluster 1 at 1.
  const std::vector<std::int32_t> more = {at(0, 5), at(4, 5)};
  hexguide::adopt_noise(labels.data(), rows, cols, more.data(), more.size(), 2, clusters);
  EXPECT_EQ(labels[at(0, 5)], 1);
  EXPECT_EQ(labels[at(4, 5)], 1);
  std::vector<std::int32_t> tie(1 * 5, -1);
  tie[0] = 1;
  tie[4] = 0;
  const std::vector<std::int32_t> middle = {2};
  EXPECT_EQ(hexguide::adopt_noise(tie.data(), 1, 5, middle.data(), 1, 2, 2), 2);
  EXPECT_EQ(tie[2], 0);
  // A listed cell already in a cluster keeps it.
  const std::vector<std::int32_t> labelled = {at(2, 6)};
  EXPECT_EQ(hexguide::adopt_noise(labels.data(), rows, cols, labelled.data(), 1, 5, clusters),
            clusters);
  EXPECT_EQ(labels[at(2, 6)], 1);
  // Only cells within max_range of the centre are adopted: (5, 11) is 5.5 cells from the
  // centre at column 6, row 5.5 (cell units from the corner), (5, 9) 3.5.
  const std::vector<std::int32_t> far_near = {at(5, 11), at(5, 9)};
  EXPECT_EQ(hexguide::adopt_noise(labels.data(), rows, cols, far_near.data(), far_near.size(), 1,
                                  clusters, 6.0, 5.5, 4.0),
            clusters + 1);
  EXPECT_EQ(labels[at(5, 11)], -1);
  EXPECT_EQ(labels[at(5, 9)], clusters);
  const std::vector<std::int32_t> off = {static_cast<std::int32_t>(rows * cols)};
  EXPECT_THROW(hexguide::adopt_noise(labels.data(), rows, cols, off.data(), 1, 2, clusters),
               std::invalid_argument);
  EXPECT_THROW(hexguide::adopt_noise(labels.data(), rows, cols, listed.data(), 1, -1, clusters),
               std::invalid_argument);
}

TEST(GridDbscan, EmptyGridsAndInvalidArguments) {
  hexguide::GridDbscan clusterer;
  EXPECT_EQ(clusterer.run(nullptr, 0, 0, nullptr).num_clusters, 0);
  EXPECT_EQ(clusterer.run(nullptr, 5, 0, nullptr).num_clusters, 0);
  EXPECT_THROW(hexguide::GridDbscan(0, 3), std::invalid_argument);
  EXPECT_THROW(hexguide::GridDbscan(1, 0), std::invalid_argument);
  EXPECT_THROW(clusterer.set_parameters(-1, 3), std::invalid_argument);
  std::vector<std::uint8_t> grid(6, 1);
  std::vector<std::int32_t> labels(6);
  EXPECT_THROW(clusterer.run(grid.data(), -1, 3, labels.data()), std::invalid_argument);
  EXPECT_THROW(clusterer.run(grid.data(), 2, 3, labels.data(), 2), std::invalid_argument);
  EXPECT_THROW(clusterer.run(nullptr, 2, 3, labels.data()), std::invalid_argument);
  // Failed calls leave the object usable.
  EXPECT_EQ(clusterer.run(grid.data(), 2, 3, labels.data()).num_clusters, 1);
}

}  // namespace
