// Point-cloud input of the perception front end: body-frame LiDAR returns are moved into the
// world frame by the robot's planar pose and cropped to the local map, a square window aligned
// with the world axes plus a height band. NaN/inf coordinates are LiDAR no-returns: they are
// dropped and counted, never an error.
#pragma once

#include <Eigen/Core>
#include <cstddef>

namespace hexguide {

// Planar pose of the robot in the world frame (metres, radians).
struct Pose2D {
  double x = 0.0;
  double y = 0.0;
  double theta = 0.0;
};

// The local map: a square of side `size` centred on (center_x, center_y), axes parallel to the
// world axes, and the band z_min <= z <= z_max of world heights (the ground is z = 0).
// This struct is the only place the defaults of the window and the band are written:
// hexguide.PerceptionConfig reads them (window_size, z_min, z_max) through the bindings.
struct CropBox {
  double center_x = 0.0;
  double center_y = 0.0;
  double size = 15.0;  // m, side of the local map
  // m; low enough that the floor beyond a drop-off (stairs down, a platform edge) is still seen,
  // so the slope at its edge can mark it.
  double z_min = -1.0;
  double z_max = 2.0;  // m; cuts ceilings but stays above the user's head
};

// Throws std::invalid_argument (naming the field) unless the box is finite, size > 0 and
// z_min <= z_max.
void validate(const CropBox& box);

// What happened to the points of one crop call; input == non_finite + outside + kept.
struct CropStats {
  std::size_t input = 0;
  std::size_t non_finite = 0;  // a NaN or inf coordinate: a no-return
  std::size_t outside = 0;     // finite, but outside the window or the height band
  std::size_t kept = 0;
};

template <typename Scalar>
using PointMatrix = Eigen::Matrix<Scalar, Eigen::Dynamic, 3, Eigen::RowMajor>;
using PointMatrixF = PointMatrix<float>;

template <typename Scalar>
using ConstPointsRef = Eigen::Ref<const PointMatrix<Scalar>>;
using PointsOutRef = Eigen::Ref<PointMatrixF>;

// Moves `n` body-frame points (x, y, z at xyz[i * stride + 0..2]) into the world frame,
// p_w = R(theta) p_b + (x, y, 0), and writes those inside `box` to `out` as packed float
// triples in input order. `out` must hold 3 * n floats. The raw form serves both Eigen arrays
// and pcl::PointXYZ (stride 4).
CropStats crop_to_world(const float* xyz, std::size_t n, std::size_t stride, const Pose2D& pose,
                        const CropBox& box, float* out);
CropStats crop_to_world(const double* xyz, std::size_t n, std::size_t stride, const Pose2D& pose,
                        const CropBox& box, float* out);

// Eigen forms: `out` must have at least points.rows() rows; its first `kept` rows are written.
CropStats crop_to_world(const ConstPointsRef<float>& points, const Pose2D& pose, const CropBox& box,
                        PointsOutRef out);
CropStats crop_to_world(const ConstPointsRef<double>& points, const Pose2D& pose,
                        const CropBox& box, PointsOutRef out);

// Allocating convenience form; `stats` may be null.
PointMatrixF crop_to_world(const ConstPointsRef<float>& points, const Pose2D& pose,
                           const CropBox& box, CropStats* stats = nullptr);

}  // namespace hexguide
