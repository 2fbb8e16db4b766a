// pcl::PointCloud<pcl::PointXYZ> forms of the point-cloud input (for callers that receive clouds
// from ROS / PCL), and the optional voxel-grid downsampling. Only pcl_common and pcl_filters
// are used, within the PCL 1.10 API.
#pragma once

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <cstddef>
#include <limits>

#include "hexguide/elevation_grid.hpp"
#include "hexguide/point_cloud.hpp"

namespace hexguide {

using PclCloud = pcl::PointCloud<pcl::PointXYZ>;

// As crop_to_world for arrays: body-frame `cloud` -> world-frame points inside `box`, written
// to `out` (resized; unorganised, is_dense = true). `out` may not alias `cloud`.
CropStats crop_to_world(const PclCloud& cloud, const Pose2D& pose, const CropBox& box,
                        PclCloud& out);

// Max-accumulates a world-frame cloud into `grid`, as the array form does.
std::size_t accumulate_max(const PclCloud& cloud, const GridGeometry& geometry, ElevationRef grid,
                           float z_accept = std::numeric_limits<float>::infinity());

// pcl::VoxelGrid with a cubic leaf: each occupied voxel becomes the centroid of its points.
// Throws std::invalid_argument for a leaf that is not finite and > 0, or so small that PCL's
// 32-bit voxel indices would overflow over the cloud's extent (PCL would otherwise warn and
// return the cloud unfiltered). Non-finite points are dropped. `out` may not alias `cloud`.
void voxel_downsample(const PclCloud& cloud, float leaf_size, PclCloud& out);

// Conversions between (n, 3) float arrays and clouds; to_pcl drops nothing (NaN rows stay,
// and then is_dense is false).
PclCloud to_pcl(const ConstPointsRef<float>& points);
PointMatrixF from_pcl(const PclCloud& cloud);

}  // namespace hexguide
