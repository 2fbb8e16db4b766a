// Ellipses that cover the clusters of an obstacle grid tightly enough to plan with: a long or
// non-convex cluster (a wall, an L-shaped corner) gets several ellipses instead of one that
// spans its free inner corner, and no ellipse covers free space the robot stands in.
//
// Each cluster starts as one minimum bounding ellipse of its cells (all four corners of every
// cell inside). A piece is split in two while
//   - its ellipse reaches into the footprint disc and comes nearer the robot than the piece's
//     own cells by more than one cell (always, whatever the cap): an L's inner corner, or an
//     ellipse spanning the robot. One that comes no nearer than the obstacle's own returns (a
//     post, a person, a wall beside the robot) stays whole: the tracker must keep seeing one
//     object exactly when it is close, and pieces that come and go there are new tracks that
//     are not reported yet. Or
//   - its ellipse's area exceeds `max_area_ratio` times the area of the piece's own cells, a
//     cell counting as at least `min_cell` wide (so the rule means the same at every
//     resolution: a one-cell shell of returns is as thick at 1.7 cm cells as at 5 cm),
// by cutting it across its principal axis at the median of its cells, and each half gets its own
// minimum ellipse. A cluster whose own ellipse is at most `min_split_length` long (2a) is not
// split for area: so short an ellipse cannot take much free space, and a person must stay one
// ellipse from scan to scan. The curved shell of returns a person gives sits near the area
// limit; split in some scans and not in others, it would give the tracker detections whose
// centres jump by half a body width, spurious velocities of metres per second.
// The pieces with the largest excess area are split first, and splitting for
// area stops once `max_ellipses` ellipses exist, so the cap bounds the planner's work while the
// worst pieces are still split. If more clusters than the cap are found, or the footprint splits
// overflow it, the ellipses farthest from the robot are dropped; both are counted.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "hexguide/bounding_ellipse.hpp"

namespace hexguide {

struct CoverOptions {
  double max_area_ratio = 4.0;    // ellipse area / area of its cells, at most
  double min_cell = 0.05;         // m, cells finer than this count as this wide
  double min_split_length = 1.0;  // m, a cluster whose ellipse is at most this long is not
                                  // split for area
  std::int32_t max_ellipses = 64;
  double footprint_x = 0.0;  // centre of the robot's footprint disc (world)
  double footprint_y = 0.0;
  double footprint_radius = 0.0;  // 0: no footprint
};

struct CoveredEllipse {
  Ellipse ellipse;
  std::int32_t cluster = 0;  // the grid cluster it covers part of
  std::int32_t cells = 0;    // cells of that part
};

struct CoverStats {
  std::int32_t clusters = 0;
  std::int32_t splits = 0;            // pieces split in two
  std::int32_t footprint_splits = 0;  // of which because they reached the footprint
  std::int32_t over_ratio = 0;  // split ellipses left above max_area_ratio (the cap was reached)
  std::int32_t dropped = 0;     // ellipses dropped to stay within max_ellipses
  bool cap_reached = false;
};

// `labels`: rows x cols int32 cluster labels (-1 free, clusters 0..n-1), read only at the
// `cells` listed (flat indices row * cols + col of every occupied cell; cells labelled -1 are
// skipped), so the grid is never scanned in full. Ellipses are in world coordinates, grid outer
// corner (x0, y0), cell side `resolution`. Throws std::invalid_argument for bad options.
std::vector<CoveredEllipse> cover_clusters(const std::int32_t* labels, std::ptrdiff_t rows,
                                           std::ptrdiff_t cols, const std::int32_t* cells,
                                           std::size_t n_cells, double x0, double y0,
                                           double resolution, const CoverOptions& options,
                                           CoverStats* stats = nullptr);

}  // namespace hexguide
