#include "hexguide/pcl_adapter.hpp"

#include <pcl/filters/voxel_grid.h>

#include <cmath>
#include <cstdint>
#include <stdexcept>

namespace hexguide {
namespace {

// pcl::PointXYZ is x, y, z and one float of padding.
constexpr std::size_t kPclStride = sizeof(pcl::PointXYZ) / sizeof(float);
static_assert(sizeof(pcl::PointXYZ) % sizeof(float) == 0, "PointXYZ must be a run of floats");

const float* raw(const PclCloud& cloud) {
  return cloud.points.empty() ? nullptr : &cloud.points[0].x;
}

void require_distinct(const PclCloud& cloud, const PclCloud& out) {
  if (&cloud == &out) {
    throw std::invalid_argument("out must not be the input cloud");
  }
}

}  // namespace

CropStats crop_to_world(const PclCloud& cloud, const Pose2D& pose, const CropBox& box,
                        PclCloud& out) {
  require_distinct(cloud, out);
  PointMatrixF packed(static_cast<Eigen::Index>(cloud.size()), 3);
  const CropStats stats =
      crop_to_world(raw(cloud), cloud.size(), kPclStride, pose, box, packed.data());
  out.resize(stats.kept);
  for (std::size_t i = 0; i < stats.kept; ++i) {
    const auto row = static_cast<Eigen::Index>(i);
    out.points[i] = pcl::PointXYZ(packed(row, 0), packed(row, 1), packed(row, 2));
  }
  out.width = static_cast<std::uint32_t>(stats.kept);
  out.height = 1;
  out.is_dense = true;
  out.header = cloud.header;
  return stats;
}

std::size_t accumulate_max(const PclCloud& cloud, const GridGeometry& geometry, ElevationRef grid,
                           float z_accept) {
  return accumulate_max(raw(cloud), cloud.size(), kPclStride, geometry, grid, z_accept);
}

void voxel_downsample(const PclCloud& cloud, float leaf_size, PclCloud& out) {
  require_distinct(cloud, out);
  if (!std::isfinite(leaf_size) || leaf_size <= 0.0f) {
    throw std::invalid_argument("leaf_size must be finite and > 0");
  }
  // Finite points only, and their extent, to check PCL's index range before it is exceeded.
  auto finite = PclCloud::Ptr(new PclCloud);
  finite->reserve(cloud.size());
  Eigen::Array3d lo = Eigen::Array3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Array3d hi = -lo;
  for (const auto& p : cloud.points) {
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) {
      finite->push_back(p);
      const Eigen::Array3d v(p.x, p.y, p.z);
      lo = lo.min(v);
      hi = hi.max(v);
    }
  }
  if (finite->empty()) {
    out.clear();
    out.header = cloud.header;
    return;
  }
  const Eigen::Array3d cells = ((hi - lo) / static_cast<double>(leaf_size)).floor() + 1.0;
  if (cells.prod() > static_cast<double>(std::numeric_limits<std::int32_t>::max())) {
    throw std::invalid_argument(
        "leaf_size is too small for the cloud's extent (voxel indices "
        "would overflow)");
  }
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(finite);
  grid.setLeafSize(leaf_size, leaf_size, leaf_size);
  grid.filter(out);
  out.header = cloud.header;
}

PclCloud to_pcl(const ConstPointsRef<float>& points) {
  PclCloud cloud;
  cloud.resize(static_cast<std::size_t>(points.rows()));
  bool dense = true;
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    auto& p = cloud.points[static_cast<std::size_t>(i)];
    p = pcl::PointXYZ(points(i, 0), points(i, 1), points(i, 2));
    dense = dense && std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
  }
  cloud.width = static_cast<std::uint32_t>(points.rows());
  cloud.height = 1;
  cloud.is_dense = dense;
  return cloud;
}

PointMatrixF from_pcl(const PclCloud& cloud) {
  PointMatrixF points(static_cast<Eigen::Index>(cloud.size()), 3);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const auto row = static_cast<Eigen::Index>(i);
    points(row, 0) = cloud.points[i].x;
    points(row, 1) = cloud.points[i].y;
    points(row, 2) = cloud.points[i].z;
  }
  return points;
}

}  // namespace hexguide
