#include "hexguide/grid_dbscan.hpp"

#include <algorithm>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace hexguide {
namespace {

// Up to this reach the window sum is a few vectorisable passes over the row; beyond it a running
// sum is cheaper.
constexpr std::int32_t kMaxTapReach = 8;
// Up to this reach a border cell reads its whole window of labels; beyond it binary searches
// over the core runs of the window's rows are cheaper.
constexpr std::int32_t kMaxWindowReadReach = 3;

// counts[x] = sum of column_sums[x .. x + 2 * reach]; column_sums is padded by `reach` zeros on
// both sides, so the window never needs a bounds check.
template <typename Count>
void window_counts(const Count* column_sums, std::int32_t cols, std::int32_t reach, Count* counts) {
  const std::int32_t width = 2 * reach + 1;
  if (reach <= kMaxTapReach) {
    std::copy(column_sums, column_sums + cols, counts);
    for (std::int32_t d = 1; d < width; ++d) {
      const Count* shifted = column_sums + d;
      for (std::int32_t x = 0; x < cols; ++x) {
        counts[x] = static_cast<Count>(counts[x] + shifted[x]);
      }
    }
    return;
  }
  std::uint64_t sum = 0;
  for (std::int32_t d = 0; d < width; ++d) {
    sum += column_sums[d];
  }
  // the padded array holds cols + 2 * reach sums, so the window slides only while a next column
  // exists: column_sums[x + width] of the last column lies one past its end
  for (std::int32_t x = 0; x < cols; ++x) {
    counts[x] = static_cast<Count>(sum);
    if (x + 1 < cols) {
      sum += column_sums[x + width];
      sum -= column_sums[x];
    }
  }
}

// Appends the columns of the occupied cells of a row, in order; eight free cells are skipped at
// a time (most of a row is free).
void occupied_columns(const std::uint8_t* occupied, std::int32_t cols,
                      std::vector<std::int32_t>& out) {
  std::int32_t x = 0;
  for (; x + 8 <= cols; x += 8) {
    std::uint64_t word;
    std::memcpy(&word, occupied + x, sizeof(word));
    if (word == 0) {
      continue;
    }
    for (std::int32_t i = 0; i < 8; ++i) {
      if (occupied[x + i] != 0) {
        out.push_back(x + i);
      }
    }
  }
  for (; x < cols; ++x) {
    if (occupied[x] != 0) {
      out.push_back(x);
    }
  }
}

// Union-find over segments with path halving. Local functions rather than members so they
// inline into the row loop (a member of a shared object is called through the PLT).
inline std::int32_t find_root(std::vector<std::int32_t>& parent, std::int32_t segment) {
  while (parent[static_cast<std::size_t>(segment)] != segment) {
    auto& up = parent[static_cast<std::size_t>(segment)];
    up = parent[static_cast<std::size_t>(up)];
    segment = up;
  }
  return segment;
}

inline void unite(std::vector<std::int32_t>& parent, std::int32_t a, std::int32_t b) {
  a = find_root(parent, a);
  b = find_root(parent, b);
  // The lower index stays the root, which the cluster numbering relies on.
  if (a < b) {
    parent[static_cast<std::size_t>(b)] = a;
  } else if (b < a) {
    parent[static_cast<std::size_t>(a)] = b;
  }
}

}  // namespace

GridDbscan::GridDbscan(int k, int min_pts) : k_(1), min_pts_(1) { set_parameters(k, min_pts); }

void GridDbscan::set_parameters(int k, int min_pts) {
  if (k < 1) {
    throw std::invalid_argument("k must be >= 1, got " + std::to_string(k));
  }
  if (min_pts < 1) {
    throw std::invalid_argument("min_pts must be >= 1, got " + std::to_string(min_pts));
  }
  k_ = k;
  min_pts_ = min_pts;
}

void check_grid_size(std::ptrdiff_t rows, std::ptrdiff_t cols) {
  if (rows < 0 || cols < 0) {
    throw std::invalid_argument("grid sizes must be non-negative");
  }
  constexpr std::ptrdiff_t kMaxSide = std::numeric_limits<std::int32_t>::max() / 4;
  if (rows > kMaxSide || cols > kMaxSide ||
      rows * cols > std::numeric_limits<std::int32_t>::max()) {
    // Runs and segments are counted in 32 bits.
    throw std::invalid_argument("grid too large: more than 2^31 - 1 cells");
  }
}

GridDbscanStats GridDbscan::run(const std::uint8_t* occupancy, std::ptrdiff_t rows,
                                std::ptrdiff_t cols, std::int32_t* labels,
                                std::ptrdiff_t row_stride, std::uint8_t* core, bool labels_free) {
  check_grid_size(rows, cols);
  if (row_stride < 0) {
    row_stride = cols;
  }
  if (row_stride < cols) {
    throw std::invalid_argument("row_stride must be >= cols");
  }
  if (rows == 0 || cols == 0) {
    return {};
  }
  if (occupancy == nullptr || labels == nullptr) {
    throw std::invalid_argument("occupancy and labels must not be null");
  }
  // A reach beyond the grid's side changes nothing: every pair of cells is already within it.
  const auto reach = static_cast<std::int32_t>(std::min<std::ptrdiff_t>(k_, std::max(rows, cols)));
  const std::int64_t window = static_cast<std::int64_t>(2 * reach + 1) * (2 * reach + 1);
  if (window <= std::numeric_limits<std::uint16_t>::max()) {
    return run_impl<std::uint16_t>(occupancy, rows, cols, row_stride, reach, labels, core,
                                   labels_free);
  }
  return run_impl<std::uint32_t>(occupancy, rows, cols, row_stride, reach, labels, core,
                                 labels_free);
}

template <typename Count>
GridDbscanStats GridDbscan::run_impl(const std::uint8_t* occupancy, std::ptrdiff_t rows,
                                     std::ptrdiff_t cols_wide, std::ptrdiff_t row_stride,
                                     std::int32_t reach, std::int32_t* labels, std::uint8_t* core,
                                     bool labels_free) {
  const auto cols = static_cast<std::int32_t>(cols_wide);
  std::vector<Count>* column_sums_ptr;
  std::vector<Count>* counts_ptr;
  if constexpr (std::is_same_v<Count, std::uint16_t>) {
    column_sums_ptr = &column_sums16_;
    counts_ptr = &counts16_;
  } else {
    column_sums_ptr = &column_sums32_;
    counts_ptr = &counts32_;
  }
  std::vector<Count>& column_sums = *column_sums_ptr;
  std::vector<Count>& counts = *counts_ptr;
  column_sums.assign(static_cast<std::size_t>(cols) + 2 * static_cast<std::size_t>(reach), 0);
  counts.resize(static_cast<std::size_t>(cols));
  occupied_.clear();
  row_first_occupied_.resize(static_cast<std::size_t>(rows) + 1);
  segments_.clear();
  runs_.clear();
  parent_.clear();
  candidates_.clear();
  row_first_segment_.resize(static_cast<std::size_t>(rows) + 1);
  row_first_run_.resize(static_cast<std::size_t>(rows) + 1);

  const std::int64_t window = static_cast<std::int64_t>(2 * reach + 1) * (2 * reach + 1);
  // A threshold above the window size can never be met; clamping keeps it representable.
  const auto min_pts = static_cast<Count>(
      std::min<std::int64_t>({min_pts_, window + 1, std::numeric_limits<Count>::max()}));
  const std::int32_t width = 2 * reach + 1;
  Count* sums = column_sums.data() + reach;

  // The occupied cells of every row, found once: the sweep adds and removes rows through them
  // and counts the windows of those cells only, so its cost follows the occupied cells rather
  // than the grid.
  for (std::ptrdiff_t y = 0; y < rows; ++y) {
    row_first_occupied_[static_cast<std::size_t>(y)] = static_cast<std::int32_t>(occupied_.size());
    occupied_columns(occupancy + y * row_stride, cols, occupied_);
  }
  row_first_occupied_[static_cast<std::size_t>(rows)] = static_cast<std::int32_t>(occupied_.size());
  auto row_begin = [&](std::ptrdiff_t y) {
    return occupied_.data() + row_first_occupied_[static_cast<std::size_t>(y)];
  };
  auto row_end_of = [&](std::ptrdiff_t y) {
    return occupied_.data() + row_first_occupied_[static_cast<std::size_t>(y) + 1];
  };
  auto add_row = [&](std::ptrdiff_t y) {
    for (const std::int32_t* x = row_begin(y); x != row_end_of(y); ++x) {
      sums[*x] = static_cast<Count>(sums[*x] + 1);
    }
  };
  auto remove_row = [&](std::ptrdiff_t y) {
    for (const std::int32_t* x = row_begin(y); x != row_end_of(y); ++x) {
      sums[*x] = static_cast<Count>(sums[*x] - 1);
    }
  };

  // Column sums over rows y-reach .. y+reach, slid down one row at a time.
  for (std::ptrdiff_t y = 0; y < std::min<std::ptrdiff_t>(reach, rows); ++y) {
    add_row(y);
  }
  for (std::ptrdiff_t y = 0; y < rows; ++y) {
    if (y + reach < rows) {
      add_row(y + reach);
    }
    const std::ptrdiff_t leaving = y - reach - 1;
    if (leaving >= 0) {
      remove_row(leaving);
    }
    const auto row_segments = static_cast<std::int32_t>(segments_.size());
    row_first_segment_[static_cast<std::size_t>(y)] = row_segments;
    row_first_run_[static_cast<std::size_t>(y)] = static_cast<std::int32_t>(runs_.size());
    const std::int32_t* first = row_begin(y);
    const std::int32_t* last = row_end_of(y);
    if (first == last) {
      continue;
    }
    // A crowded row (or a wide reach) counts every window in a few vectorised passes; a sparse
    // one sums the window of each occupied cell. Both give the same counts.
    const auto occupied_in_row = static_cast<std::int64_t>(last - first);
    const bool dense = reach > kMaxTapReach || occupied_in_row * width > cols;
    if (dense) {
      window_counts(column_sums.data(), cols, reach, counts.data());
    }
    core_flags_.resize(static_cast<std::size_t>(occupied_in_row));
    for (std::int64_t i = 0; i < occupied_in_row; ++i) {
      const std::int32_t x = first[i];
      Count count = 0;
      if (dense) {
        count = counts[static_cast<std::size_t>(x)];
      } else {
        const Count* column = column_sums.data() + x;  // the window's first column
        for (std::int32_t d = 0; d < width; ++d) {
          count = static_cast<Count>(count + column[d]);
        }
      }
      core_flags_[static_cast<std::size_t>(i)] = count >= min_pts ? 1 : 0;
    }

    // Core runs (consecutive core cells) and the non-core occupied cells, in column order.
    const std::int64_t row_base = static_cast<std::int64_t>(y) * cols;
    const std::uint8_t* is_core = core_flags_.data();
    for (std::int64_t i = 0; i < occupied_in_row;) {
      const std::int32_t begin = first[i];
      if (is_core[i] == 0) {
        candidates_.push_back(row_base + begin);
        ++i;
        continue;
      }
      std::int32_t x = begin + 1;
      ++i;
      while (i < occupied_in_row && first[i] == x && is_core[i] != 0) {
        ++x;
        ++i;
      }
      const auto segment_count = static_cast<std::int32_t>(segments_.size());
      if (segment_count > row_segments && begin - (segments_.back().end - 1) <= reach) {
        segments_.back().end = x;
      } else {
        segments_.push_back({begin, x});
        parent_.push_back(static_cast<std::int32_t>(segments_.size()) - 1);
      }
      runs_.push_back({begin, x, static_cast<std::int32_t>(segments_.size()) - 1});
    }

    // Join this row's segments with those of the rows above within reach. Segments of a row are
    // disjoint even when widened by `reach` to the right, so one merge-like sweep per row pair
    // finds every touching pair.
    const auto row_end = static_cast<std::int32_t>(segments_.size());
    if (row_end == row_segments) {
      continue;
    }
    for (std::int32_t d = 1; d <= reach && d <= y; ++d) {
      std::int32_t j = row_first_segment_[static_cast<std::size_t>(y - d)];
      const std::int32_t j_end = row_first_segment_[static_cast<std::size_t>(y - d + 1)];
      std::int32_t i = row_segments;
      while (i < row_end && j < j_end) {
        const Segment a = segments_[static_cast<std::size_t>(i)];
        const Segment b = segments_[static_cast<std::size_t>(j)];
        if (b.end - 1 + reach < a.begin) {
          ++j;
        } else if (a.end - 1 + reach < b.begin) {
          ++i;
        } else {
          unite(parent_, i, j);
          if (a.end < b.end) {
            ++i;
          } else {
            ++j;
          }
        }
      }
    }
  }
  row_first_segment_[static_cast<std::size_t>(rows)] = static_cast<std::int32_t>(segments_.size());
  row_first_run_[static_cast<std::size_t>(rows)] = static_cast<std::int32_t>(runs_.size());

  // Roots are the lowest segment of their set, so numbering roots in order numbers clusters in
  // raster order of their first core cell.
  GridDbscanStats stats;
  segment_label_.resize(segments_.size());
  for (std::size_t s = 0; s < segments_.size(); ++s) {
    const std::int32_t root = find_root(parent_, static_cast<std::int32_t>(s));
    segment_label_[s] = root == static_cast<std::int32_t>(s)
                            ? stats.num_clusters++
                            : segment_label_[static_cast<std::size_t>(root)];
  }

  const std::size_t cells = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
  if (!labels_free) {
    std::memset(labels, 0xFF, cells * sizeof(std::int32_t));  // all bytes 0xFF is -1
  }
  if (core != nullptr) {
    std::memset(core, 0, cells);
  }
  for (std::ptrdiff_t y = 0; y < rows; ++y) {
    std::int32_t* row_labels = labels + y * cols;
    for (std::int32_t r = row_first_run_[static_cast<std::size_t>(y)];
         r < row_first_run_[static_cast<std::size_t>(y) + 1]; ++r) {
      const Run& run = runs_[static_cast<std::size_t>(r)];
      std::fill(row_labels + run.begin, row_labels + run.end,
                segment_label_[static_cast<std::size_t>(run.segment)]);
      stats.num_core += run.end - run.begin;
      if (core != nullptr) {
        std::memset(core + y * cols + run.begin, 1, static_cast<std::size_t>(run.end - run.begin));
      }
    }
  }

  // Border cells join the lowest-numbered cluster within reach: scikit-learn expands clusters
  // one after another in that order, so the first to reach a border cell is the lowest.
  // Until they are written, only core cells carry labels, so for a small reach the window of the
  // label grid itself is read: as unsigned, -1 is the largest value and the minimum is the
  // lowest cluster, or -1 when there is none. A wide reach searches the rows' core runs instead.
  candidate_labels_.resize(candidates_.size());
  const bool read_window = reach <= kMaxWindowReadReach;
  for (std::size_t c = 0; c < candidates_.size(); ++c) {
    const std::int64_t cell = candidates_[c];
    const std::ptrdiff_t y = cell / cols;
    const auto x = static_cast<std::int32_t>(cell % cols);
    if (!read_window) {
      candidate_labels_[c] = lowest_label_within_reach(y, x, rows, reach);
      continue;
    }
    const std::ptrdiff_t y0 = std::max<std::ptrdiff_t>(0, y - reach);
    const std::ptrdiff_t y1 = std::min<std::ptrdiff_t>(rows - 1, y + reach);
    const std::int32_t x0 = std::max(0, x - reach);
    const std::int32_t x1 = std::min(cols - 1, x + reach);
    std::uint32_t best = std::numeric_limits<std::uint32_t>::max();
    for (std::ptrdiff_t yy = y0; yy <= y1; ++yy) {
      const auto* row = reinterpret_cast<const std::uint32_t*>(labels + yy * cols);
      for (std::int32_t xx = x0; xx <= x1; ++xx) {
        best = std::min(best, row[xx]);
      }
    }
    candidate_labels_[c] =
        best == std::numeric_limits<std::uint32_t>::max() ? -1 : static_cast<std::int32_t>(best);
  }
  for (std::size_t c = 0; c < candidates_.size(); ++c) {
    labels[candidates_[c]] = candidate_labels_[c];
    if (candidate_labels_[c] >= 0) {
      ++stats.num_border;
    } else {
      ++stats.num_noise;
    }
  }
  return stats;
}

std::int32_t GridDbscan::lowest_label_within_reach(std::ptrdiff_t row, std::int32_t col,
                                                   std::ptrdiff_t rows, std::int32_t reach) const {
  std::int32_t best = -1;
  const std::ptrdiff_t y0 = std::max<std::ptrdiff_t>(0, row - reach);
  const std::ptrdiff_t y1 = std::min<std::ptrdiff_t>(rows - 1, row + reach);
  for (std::ptrdiff_t y = y0; y <= y1; ++y) {
    const Run* first = runs_.data() + row_first_run_[static_cast<std::size_t>(y)];
    const Run* last = runs_.data() + row_first_run_[static_cast<std::size_t>(y) + 1];
    // First run whose last cell is at or right of col - reach.
    const Run* run =
        std::partition_point(first, last, [&](const Run& r) { return r.end - 1 < col - reach; });
    for (; run != last && run->begin <= col + reach; ++run) {
      const std::int32_t label = segment_label_[static_cast<std::size_t>(run->segment)];
      if (best < 0 || label < best) {
        best = label;
      }
    }
  }
  return best;
}

GridDbscanStats grid_dbscan(const std::uint8_t* occupancy, std::ptrdiff_t rows, std::ptrdiff_t cols,
                            int k, int min_pts, std::int32_t* labels) {
  GridDbscan clusterer(k, min_pts);
  return clusterer.run(occupancy, rows, cols, labels);
}

std::int32_t adopt_noise(std::int32_t* labels, std::ptrdiff_t rows, std::ptrdiff_t cols,
                         const std::int32_t* cells, std::size_t n_cells, std::int32_t reach,
                         std::int32_t clusters, double centre_col, double centre_row,
                         double max_range) {
  if (rows < 0 || cols < 0 || reach < 0 || clusters < 0 || !(max_range >= 0.0)) {
    throw std::invalid_argument("adopt_noise: sizes, reach, clusters and range must be >= 0");
  }
  const double range2 = max_range * max_range;
  if (n_cells > 0 && (labels == nullptr || cells == nullptr)) {
    throw std::invalid_argument("adopt_noise: null labels or cells");
  }
  const std::ptrdiff_t total = rows * cols;
  for (std::size_t i = 0; i < n_cells; ++i) {
    const std::int32_t cell = cells[i];
    if (cell < 0 || cell >= total) {
      throw std::invalid_argument("adopt_noise: cells must be flat indices into the grid");
    }
    if (labels[cell] >= 0) {
      continue;
    }
    const std::ptrdiff_t row = cell / cols;
    const std::ptrdiff_t col = cell % cols;
    const double dx = static_cast<double>(col) + 0.5 - centre_col;
    const double dy = static_cast<double>(row) + 0.5 - centre_row;
    if (dx * dx + dy * dy > range2) {
      continue;
    }
    std::int32_t best = -1;
    std::ptrdiff_t best_d2 = 0;
    auto consider = [&](std::ptrdiff_t y, std::ptrdiff_t x) {
      if (y < 0 || y >= rows || x < 0 || x >= cols) {
        return;
      }
      const std::int32_t label = labels[y * cols + x];
      if (label < 0) {
        return;
      }
      const std::ptrdiff_t d2 = (y - row) * (y - row) + (x - col) * (x - col);
      if (best < 0 || d2 < best_d2 || (d2 == best_d2 && label < best)) {
        best = label;
        best_d2 = d2;
      }
    };
    // Square rings outwards: every cell of ring d is at least d away, so the search ends once
    // a cluster nearer than that is found (most noise cells lie next to their obstacle).
    for (std::ptrdiff_t d = 1; d <= reach; ++d) {
      if (best >= 0 && best_d2 < d * d) {
        break;
      }
      for (std::ptrdiff_t x = col - d; x <= col + d; ++x) {
        consider(row - d, x);
        consider(row + d, x);
      }
      for (std::ptrdiff_t y = row - d + 1; y <= row + d - 1; ++y) {
        consider(y, col - d);
        consider(y, col + d);
      }
    }
    labels[cell] = best >= 0 ? best : clusters++;
  }
  return clusters;
}

}  // namespace hexguide
