#include "hexguide/elevation_grid.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace hexguide {
namespace {

// The binning rule of accumulate_max and compact_ground, which must agree cell for cell.
class CellLocator {
 public:
  explicit CellLocator(const GridGeometry& geometry)
      : x0_(geometry.origin_x),
        y0_(geometry.origin_y),
        inv_res_(1.0 / geometry.resolution),
        nx_(static_cast<double>(geometry.nx)),
        ny_(static_cast<double>(geometry.ny)) {}

  // The cell (ix, iy) of (x, y); false outside the grid or for a non-finite coordinate.
  bool locate(double x, double y, Eigen::Index& ix, Eigen::Index& iy) const {
    // A multiplied reciprocal: two divisions per point were a third of the time.
    const double fx = (x - x0_) * inv_res_;
    const double fy = (y - y0_) * inv_res_;
    // Written so that NaN and +-inf fail the test; truncation equals floor for fx >= 0.
    if (!(fx >= 0.0 && fx < nx_ && fy >= 0.0 && fy < ny_)) {
      return false;
    }
    ix = static_cast<Eigen::Index>(fx);
    iy = static_cast<Eigen::Index>(fy);
    return true;
  }

 private:
  double x0_;
  double y0_;
  double inv_res_;
  double nx_;
  double ny_;
};

// A height that is binned: finite and at most the limit.
bool accepted_height(float z, float limit) { return std::isfinite(z) && z <= limit; }

template <typename Scalar>
std::size_t accumulate_impl(const Scalar* xyz, std::size_t n, std::size_t stride,
                            const GridGeometry& geometry, ElevationRef grid, float z_accept) {
  validate(geometry);
  if (grid.rows() != geometry.ny || grid.cols() != geometry.nx) {
    throw std::invalid_argument("grid must have shape (geometry.ny, geometry.nx)");
  }
  if (stride < 3) {
    throw std::invalid_argument("stride must be >= 3");
  }
  if (n > 0 && xyz == nullptr) {
    throw std::invalid_argument("xyz must not be null");
  }
  if (std::isnan(z_accept)) {
    throw std::invalid_argument("z_accept must not be NaN");
  }
  const CellLocator locator(geometry);
  float* data = grid.data();
  const Eigen::Index row_stride = grid.outerStride();
  std::size_t binned = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Scalar* p = xyz + i * stride;
    const auto z = static_cast<float>(p[2]);
    Eigen::Index ix = 0;
    Eigen::Index iy = 0;
    if (!accepted_height(z, z_accept) ||
        !locator.locate(static_cast<double>(p[0]), static_cast<double>(p[1]), ix, iy)) {
      continue;
    }
    float& cell = data[iy * row_stride + ix];
    // Branch-free: which point is the highest is data, not a predictable pattern. A NaN (empty)
    // cell compares false and takes z.
    cell = cell > z ? cell : z;
    ++binned;
  }
  return binned;
}

template <typename Scalar>
std::size_t accumulate_ref(const ConstPointsRef<Scalar>& points, const GridGeometry& geometry,
                           ElevationRef grid, float z_accept) {
  const auto stride =
      points.rows() > 1 ? static_cast<std::size_t>(points.outerStride()) : std::size_t{3};
  return accumulate_impl(points.data(), static_cast<std::size_t>(points.rows()), stride, geometry,
                         grid, z_accept);
}

}  // namespace

void validate(const GridGeometry& geometry) {
  if (!std::isfinite(geometry.origin_x) || !std::isfinite(geometry.origin_y)) {
    throw std::invalid_argument("geometry origin must be finite");
  }
  if (!std::isfinite(geometry.resolution) || geometry.resolution <= 0.0) {
    throw std::invalid_argument("resolution must be finite and > 0");
  }
  if (geometry.nx < 1 || geometry.ny < 1) {
    throw std::invalid_argument("grid shape must be at least 1 x 1");
  }
}

GridGeometry centered_grid(double center_x, double center_y, double size, double resolution) {
  if (!std::isfinite(center_x) || !std::isfinite(center_y)) {
    throw std::invalid_argument("grid center must be finite");
  }
  if (!std::isfinite(size) || size <= 0.0) {
    throw std::invalid_argument("size must be finite and > 0");
  }
  if (!std::isfinite(resolution) || resolution <= 0.0) {
    throw std::invalid_argument("resolution must be finite and > 0");
  }
  const double cells = std::round(size / resolution);
  if (cells < 1.0 || cells > 1.0e5) {
    throw std::invalid_argument("size / resolution must be between 1 and 1e5 cells");
  }
  GridGeometry geometry;
  geometry.resolution = resolution;
  geometry.nx = static_cast<Eigen::Index>(cells);
  geometry.ny = geometry.nx;
  const double half = 0.5 * cells * resolution;
  geometry.origin_x = std::round((center_x - half) / resolution) * resolution;
  geometry.origin_y = std::round((center_y - half) / resolution) * resolution;
  return geometry;
}

CropBox crop_box_of(const GridGeometry& geometry, double z_min, double z_max) {
  validate(geometry);
  if (geometry.nx != geometry.ny) {
    throw std::invalid_argument("crop_box_of needs a square grid");
  }
  CropBox box;
  box.size = static_cast<double>(geometry.nx) * geometry.resolution;
  box.center_x = geometry.origin_x + 0.5 * box.size;
  box.center_y = geometry.origin_y + 0.5 * box.size;
  box.z_min = z_min;
  box.z_max = z_max;
  validate(box);
  return box;
}

std::size_t accumulate_max(const float* xyz, std::size_t n, std::size_t stride,
                           const GridGeometry& geometry, ElevationRef grid, float z_accept) {
  return accumulate_impl(xyz, n, stride, geometry, grid, z_accept);
}

std::size_t accumulate_max(const double* xyz, std::size_t n, std::size_t stride,
                           const GridGeometry& geometry, ElevationRef grid, float z_accept) {
  return accumulate_impl(xyz, n, stride, geometry, grid, z_accept);
}

std::size_t accumulate_max(const ConstPointsRef<float>& points, const GridGeometry& geometry,
                           ElevationRef grid, float z_accept) {
  return accumulate_ref(points, geometry, grid, z_accept);
}

std::size_t accumulate_max(const ConstPointsRef<double>& points, const GridGeometry& geometry,
                           ElevationRef grid, float z_accept) {
  return accumulate_ref(points, geometry, grid, z_accept);
}

std::size_t compact_ground(const float* xyz, std::size_t n, const GridGeometry& geometry,
                           float z_max, float* out) {
  validate(geometry);
  if (n > 0 && (xyz == nullptr || out == nullptr)) {
    throw std::invalid_argument("xyz and out must not be null");
  }
  if (std::isnan(z_max)) {
    throw std::invalid_argument("z_max must not be NaN");
  }
  const double x0 = geometry.origin_x;
  const double y0 = geometry.origin_y;
  const double res = geometry.resolution;
  const CellLocator locator(geometry);
  std::size_t count = 0;
  Eigen::Index last = -1;
  for (std::size_t i = 0; i < n; ++i) {
    const float* p = xyz + 3 * i;
    const float z = p[2];
    Eigen::Index ix = 0;
    Eigen::Index iy = 0;
    if (!accepted_height(z, z_max) ||
        !locator.locate(static_cast<double>(p[0]), static_cast<double>(p[1]), ix, iy)) {
      continue;
    }
    const Eigen::Index cell = iy * geometry.nx + ix;
    if (cell == last) {
      float& top = out[3 * (count - 1) + 2];
      top = top > z ? top : z;
      continue;
    }
    float* q = out + 3 * count;
    q[0] = static_cast<float>(x0 + (static_cast<double>(ix) + 0.5) * res);
    q[1] = static_cast<float>(y0 + (static_cast<double>(iy) + 0.5) * res);
    q[2] = z;
    ++count;
    last = cell;
  }
  return count;
}

void reset_elevation(ElevationRef grid) {
  grid.setConstant(std::numeric_limits<float>::quiet_NaN());
}

ElevationMatrix elevation_grid(const ConstPointsRef<float>& points, const GridGeometry& geometry) {
  validate(geometry);
  ElevationMatrix grid(geometry.ny, geometry.nx);
  reset_elevation(grid);
  accumulate_max(points, geometry, grid);
  return grid;
}

}  // namespace hexguide
