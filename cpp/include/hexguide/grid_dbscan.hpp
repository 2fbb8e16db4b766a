// Grid DBSCAN (the paper's k-order eight-connected DBSCAN, Algorithm 1) on an occupancy grid.
//
// Semantics: the neighbourhood of an occupied cell is the set of occupied cells in the
// (2k+1) x (2k+1) block centred on it, itself included; the cell is a core cell when that count
// is >= min_pts. This is exactly DBSCAN with the Chebyshev metric on cell indices and eps = k.
// Core cells within Chebyshev distance k of each other share a cluster; a non-core occupied cell
// with a core cell within reach (a border cell) joins the lowest-numbered such cluster; the rest
// is noise. Clusters are numbered 0..n-1 in raster order of their first core cell, which is the
// numbering scikit-learn's DBSCAN gives when fed the occupied cells in row-major order.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace hexguide {

struct GridDbscanStats {
  std::int32_t num_clusters = 0;
  std::int64_t num_core = 0;
  std::int64_t num_border = 0;
  std::int64_t num_noise = 0;
};

// Throws std::invalid_argument for negative sizes or a grid larger than GridDbscan::run takes
// (2^31 - 1 cells). Callers that copy a grid before running check it first.
void check_grid_size(std::ptrdiff_t rows, std::ptrdiff_t cols);

// Holds the workspace (column sums, row buffers, runs, union-find) so repeated calls on grids of
// similar size allocate nothing. Not thread-safe: use one object per thread.
class GridDbscan {
 public:
  // Throws std::invalid_argument unless k >= 1 and min_pts >= 1.
  explicit GridDbscan(int k = 1, int min_pts = 3);

  // Same checks as the constructor; the workspace is kept.
  void set_parameters(int k, int min_pts);

  int k() const { return k_; }
  int min_pts() const { return min_pts_; }

  // `occupancy`: rows x cols bytes, row-major with `row_stride` bytes between rows (cols when
  // negative); any non-zero byte is an occupied cell. `labels`: rows x cols int32, contiguous
  // row-major, fully overwritten (-1 for free and noise cells). Throws std::invalid_argument for
  // negative sizes, null pointers with a non-empty grid, or row_stride < cols. When `core` is
  // not null it receives rows x cols bytes (contiguous): 1 for core cells, 0 elsewhere.
  // `labels_free`: the caller guarantees that `labels` already holds -1 in every cell (a grid
  // reset at the few cells a previous labelling set), so only the occupied cells are written
  // and a large, mostly free grid is not rewritten whole.
  GridDbscanStats run(const std::uint8_t* occupancy, std::ptrdiff_t rows, std::ptrdiff_t cols,
                      std::int32_t* labels, std::ptrdiff_t row_stride = -1,
                      std::uint8_t* core = nullptr, bool labels_free = false);

 private:
  struct Segment {
    // Core runs of one row closer than k to each other are one segment: they are connected, and
    // keeping segments disjoint after dilation keeps the row-to-row sweep exact.
    std::int32_t begin;
    std::int32_t end;  // exclusive
  };
  struct Run {
    std::int32_t begin;
    std::int32_t end;  // exclusive
    std::int32_t segment;
  };

  template <typename Count>
  GridDbscanStats run_impl(const std::uint8_t* occupancy, std::ptrdiff_t rows, std::ptrdiff_t cols,
                           std::ptrdiff_t row_stride, std::int32_t reach, std::int32_t* labels,
                           std::uint8_t* core, bool labels_free);

  std::int32_t lowest_label_within_reach(std::ptrdiff_t row, std::int32_t col, std::ptrdiff_t rows,
                                         std::int32_t reach) const;

  int k_;
  int min_pts_;

  std::vector<std::uint16_t> column_sums16_;
  std::vector<std::uint32_t> column_sums32_;
  std::vector<std::uint16_t> counts16_;
  std::vector<std::uint32_t> counts32_;
  std::vector<std::int32_t> occupied_;  // columns of the occupied cells, row after row
  std::vector<std::int32_t> row_first_occupied_;
  std::vector<std::uint8_t> core_flags_;  // per occupied cell of the current row: 1 if core
  std::vector<Segment> segments_;
  std::vector<std::int32_t> row_first_segment_;
  std::vector<Run> runs_;
  std::vector<std::int32_t> row_first_run_;
  std::vector<std::int32_t> parent_;
  std::vector<std::int32_t> segment_label_;
  std::vector<std::int64_t> candidates_;
  std::vector<std::int32_t> candidate_labels_;
};

// One-shot convenience: labels = grid DBSCAN of a contiguous rows x cols occupancy grid.
GridDbscanStats grid_dbscan(const std::uint8_t* occupancy, std::ptrdiff_t rows, std::ptrdiff_t cols,
                            int k, int min_pts, std::int32_t* labels);

// Keeps the noise cells that are obstacles on their own evidence (an upright surface or a tall
// return within one cell: a bench's leg, a wall's end seen at a grazing angle, which are sparser
// than min_pts in a block and would otherwise be dropped). Each of the listed `cells` (flat
// indices) that is labelled -1 joins the cluster of the nearest labelled cell within `reach`
// cells (Chebyshev block, nearest by Euclidean distance, ties to the lower label), or, with none
// there, starts cluster `clusters`, `clusters + 1`, ..., which later listed cells within reach
// join. `clusters` is the number of clusters in `labels` (0..clusters-1); returns the number
// after. Only cells whose centres lie within `max_range` cells of (centre_col, centre_row), in
// cell units from the grid's corner, are adopted (infinity: all). Throws std::invalid_argument
// for bad sizes, a negative reach or range, or a cell off the grid.
std::int32_t adopt_noise(std::int32_t* labels, std::ptrdiff_t rows, std::ptrdiff_t cols,
                         const std::int32_t* cells, std::size_t n_cells, std::int32_t reach,
                         std::int32_t clusters, double centre_col = 0.0, double centre_row = 0.0,
                         double max_range = std::numeric_limits<double>::infinity());

}  // namespace hexguide
