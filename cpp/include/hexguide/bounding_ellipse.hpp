// Minimum-area bounding ellipses (MBEs) of point sets and of grid clusters.
//
// The downstream control barrier functions trust these ellipses to contain the obstacle, so every
// ellipse returned here contains every input point (for clusters: all four corners of every
// cell), and its area is within a relative `tolerance` of the minimum.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace hexguide {

// Centre (cx, cy), semi-axes a >= b > 0, and the angle of the a-axis from +x in (-pi/2, pi/2].
struct Ellipse {
  double cx = 0.0;
  double cy = 0.0;
  double a = 0.0;
  double b = 0.0;
  double theta = 0.0;
};

// `angle` moved by a whole number of half turns into (-pi/2, pi/2], the range of Ellipse::theta
// (an ellipse is symmetric under a half turn).
double wrap_half_turn(double angle);

struct EllipseOptions {
  // Optimality target of the dual (Khachiyan) problem: the returned area exceeds the minimum
  // by a relative ~1.5 * tolerance at most.
  double tolerance = 1e-9;
  // Cap on iterations; if reached, the ellipse still contains every point, only less tightly.
  int max_iterations = 20000;
};

// (p - c)^T A (p - c) for the ellipse's shape matrix A: <= 1 inside, 1 on the boundary.
double ellipse_level(const Ellipse& ellipse, double x, double y);

// Minimum-area ellipse containing `n` points stored as interleaved (x, y) pairs. Throws
// std::invalid_argument when n == 0, a coordinate is not finite, or the points are (nearly)
// collinear, for which the minimum ellipse degenerates to a segment.
Ellipse min_bounding_ellipse(const double* xy, std::size_t n, const EllipseOptions& options = {});
Ellipse min_bounding_ellipse(const std::vector<Eigen::Vector2d>& points,
                             const EllipseOptions& options = {});

// One ellipse per cluster of a label grid (rows x cols int32, row-major, -1 free/noise, clusters
// 0..n-1 with n = max label + 1), in world coordinates: cell (iy, ix) spans
// [x0 + ix * res, x0 + (ix + 1) * res] x [y0 + iy * res, y0 + (iy + 1) * res]. Each ellipse
// contains all four corners of every cell of its cluster; a cell's corners are never collinear,
// so one cell, two cells and straight lines of cells all give b > 0. Throws std::invalid_argument
// for labels < -1, a cluster number without cells, or resolution <= 0.
std::vector<Ellipse> cluster_ellipses(const std::int32_t* labels, std::ptrdiff_t rows,
                                      std::ptrdiff_t cols, double x0, double y0, double resolution,
                                      const EllipseOptions& options = {});

// The ellipse of one set of cells: `n` cells given as interleaved (ix, iy) index pairs (any
// order, duplicates allowed) on the grid with outer corner (x0, y0) and cell side `resolution`;
// it contains all four corners of every cell. Throws std::invalid_argument for n == 0.
Ellipse cells_ellipse(const std::int32_t* cells, std::size_t n, double x0, double y0,
                      double resolution, const EllipseOptions& options = {});

}  // namespace hexguide
