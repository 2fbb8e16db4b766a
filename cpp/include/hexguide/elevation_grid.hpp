// Elevation grid of the local map (the matrix Q of the paper, Sec. III.B(2)): the highest world
// z of the points falling in each cell, NaN where no point fell ("unknown", never ground).
// Grids are row-major [iy, ix]; cell (iy, ix) covers
// [x0 + ix res, x0 + (ix + 1) res) x [y0 + iy res, y0 + (iy + 1) res), centre at + 0.5 res.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "hexguide/point_cloud.hpp"

namespace hexguide {

using ElevationMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using BinaryMatrix = Eigen::Matrix<std::uint8_t, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using ElevationRef = Eigen::Ref<ElevationMatrix>;
using ConstElevationRef = Eigen::Ref<const ElevationMatrix>;
using BinaryRef = Eigen::Ref<BinaryMatrix>;

// Where a grid lies in the world: the outer corner of cell [0, 0], the cell side, and the size.
struct GridGeometry {
  double origin_x = 0.0;
  double origin_y = 0.0;
  double resolution = 0.05;
  Eigen::Index nx = 300;  // columns, along x
  Eigen::Index ny = 300;  // rows, along y
};

// Throws std::invalid_argument unless the origin is finite, resolution > 0 and nx, ny >= 1.
void validate(const GridGeometry& geometry);

// An n x n grid with n = round(size / resolution) whose centre is within half a cell of
// (center_x, center_y): the origin is snapped to a multiple of the resolution so that cells of
// successive frames coincide while the robot moves.
GridGeometry centered_grid(double center_x, double center_y, double size, double resolution);

// The CropBox that keeps exactly the points landing inside `geometry` (plus a height band).
CropBox crop_box_of(const GridGeometry& geometry, double z_min, double z_max);

// Max-accumulates world-frame points into `grid` (ny x nx, NaN = empty so far): a point with
// z <= z_accept at cell (iy, ix) = (floor((y - y0) * (1 / res)), floor((x - x0) * (1 / res)))
// (in double precision) raises that
// cell to max(cell, z). Points outside the grid, non-finite points and points above z_accept
// are skipped. Returns how many points were binned. The raw form reads x, y, z at
// xyz[i * stride + 0..2].
std::size_t accumulate_max(const float* xyz, std::size_t n, std::size_t stride,
                           const GridGeometry& geometry, ElevationRef grid,
                           float z_accept = std::numeric_limits<float>::infinity());
std::size_t accumulate_max(const double* xyz, std::size_t n, std::size_t stride,
                           const GridGeometry& geometry, ElevationRef grid,
                           float z_accept = std::numeric_limits<float>::infinity());
std::size_t accumulate_max(const ConstPointsRef<float>& points, const GridGeometry& geometry,
                           ElevationRef grid,
                           float z_accept = std::numeric_limits<float>::infinity());
std::size_t accumulate_max(const ConstPointsRef<double>& points, const GridGeometry& geometry,
                           ElevationRef grid,
                           float z_accept = std::numeric_limits<float>::infinity());

// The sliding window's memory of one scan: its world-frame points with z <= z_max that land in
// `geometry`, where each run of consecutive points in one cell becomes a single record at the
// cell centre carrying the run's highest z. Binning the records into any grid on the same
// lattice (origins a multiple of the resolution apart, as centered_grid makes them) gives every
// cell the maximum that binning the points would (but for points within rounding error of a
// cell edge, which may land on either side), from far fewer points when cells are coarse:
// a ring of returns walks through each cell in turn. Writes packed triples to `out` (room for n
// points); returns the number of records.
std::size_t compact_ground(const float* xyz, std::size_t n, const GridGeometry& geometry,
                           float z_max, float* out);

// Sets every cell to NaN (unknown).
void reset_elevation(ElevationRef grid);

// A new elevation grid of world-frame points.
ElevationMatrix elevation_grid(const ConstPointsRef<float>& points, const GridGeometry& geometry);

}  // namespace hexguide
