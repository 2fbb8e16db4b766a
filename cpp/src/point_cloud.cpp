#include "hexguide/point_cloud.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace hexguide {
namespace {

void require_finite(double value, const char* name) {
  if (!std::isfinite(value)) {
    throw std::invalid_argument(std::string(name) + " must be finite");
  }
}

template <typename Scalar>
CropStats crop_impl(const Scalar* xyz, std::size_t n, std::size_t stride, const Pose2D& pose,
                    const CropBox& box, float* out) {
  validate(box);
  require_finite(pose.x, "pose.x");
  require_finite(pose.y, "pose.y");
  require_finite(pose.theta, "pose.theta");
  if (stride < 3) {
    throw std::invalid_argument("stride must be >= 3");
  }
  if (n > 0 && (xyz == nullptr || out == nullptr)) {
    throw std::invalid_argument("xyz and out must not be null");
  }
  const double c = std::cos(pose.theta);
  const double s = std::sin(pose.theta);
  const double half = 0.5 * box.size;
  // Window bounds relative to the robot, so the rotated offsets are compared directly.
  const double x_lo = box.center_x - half - pose.x;
  const double x_hi = box.center_x + half - pose.x;
  const double y_lo = box.center_y - half - pose.y;
  const double y_hi = box.center_y + half - pose.y;

  CropStats stats;
  stats.input = n;
  std::size_t kept = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Scalar* p = xyz + i * stride;
    const double bx = static_cast<double>(p[0]);
    const double by = static_cast<double>(p[1]);
    const double bz = static_cast<double>(p[2]);
    // x - x == 0 only for finite x: one test covers NaN and both infinities.
    if ((bx - bx) != 0.0 || (by - by) != 0.0 || (bz - bz) != 0.0) {
      ++stats.non_finite;
      continue;
    }
    const double dx = c * bx - s * by;
    const double dy = s * bx + c * by;
    // Half-open window [lo, hi) so adjacent windows never share a point.
    if (dx < x_lo || dx >= x_hi || dy < y_lo || dy >= y_hi || bz < box.z_min || bz > box.z_max) {
      continue;
    }
    float* q = out + 3 * kept;
    q[0] = static_cast<float>(dx + pose.x);
    q[1] = static_cast<float>(dy + pose.y);
    q[2] = static_cast<float>(bz);
    ++kept;
  }
  stats.kept = kept;
  stats.outside = n - stats.non_finite - kept;
  return stats;
}

template <typename Scalar>
CropStats crop_ref(const ConstPointsRef<Scalar>& points, const Pose2D& pose, const CropBox& box,
                   PointsOutRef out) {
  if (out.rows() < points.rows()) {
    throw std::invalid_argument("out must have at least as many rows as points");
  }
  // The input is read through its row stride (a view of wider rows needs no copy); the output
  // is written as packed triples, so a strided output view goes through a packed buffer.
  const auto n = static_cast<std::size_t>(points.rows());
  const auto stride =
      points.rows() > 1 ? static_cast<std::size_t>(points.outerStride()) : std::size_t{3};
  if (out.rows() > 1 && out.outerStride() != 3) {
    PointMatrixF packed(points.rows(), 3);
    const CropStats stats = crop_impl(points.data(), n, stride, pose, box, packed.data());
    out.topRows(static_cast<Eigen::Index>(stats.kept)) =
        packed.topRows(static_cast<Eigen::Index>(stats.kept));
    return stats;
  }
  return crop_impl(points.data(), n, stride, pose, box, out.data());
}

}  // namespace

void validate(const CropBox& box) {
  require_finite(box.center_x, "box.center_x");
  require_finite(box.center_y, "box.center_y");
  require_finite(box.size, "box.size");
  if (box.size <= 0.0) {
    throw std::invalid_argument("box.size must be > 0");
  }
  // Infinite height limits are allowed: they mean "no limit on that side".
  if (std::isnan(box.z_min) || std::isnan(box.z_max)) {
    throw std::invalid_argument("box.z_min and box.z_max must not be NaN");
  }
  if (box.z_min > box.z_max) {
    throw std::invalid_argument("box.z_min must be <= box.z_max");
  }
}

CropStats crop_to_world(const float* xyz, std::size_t n, std::size_t stride, const Pose2D& pose,
                        const CropBox& box, float* out) {
  return crop_impl(xyz, n, stride, pose, box, out);
}

CropStats crop_to_world(const double* xyz, std::size_t n, std::size_t stride, const Pose2D& pose,
                        const CropBox& box, float* out) {
  return crop_impl(xyz, n, stride, pose, box, out);
}

CropStats crop_to_world(const ConstPointsRef<float>& points, const Pose2D& pose, const CropBox& box,
                        PointsOutRef out) {
  return crop_ref(points, pose, box, out);
}

CropStats crop_to_world(const ConstPointsRef<double>& points, const Pose2D& pose,
                        const CropBox& box, PointsOutRef out) {
  return crop_ref(points, pose, box, out);
}

PointMatrixF crop_to_world(const ConstPointsRef<float>& points, const Pose2D& pose,
                           const CropBox& box, CropStats* stats) {
  PointMatrixF out(points.rows(), 3);
  const CropStats result = crop_ref<float>(points, pose, box, out);
  out.conservativeResize(static_cast<Eigen::Index>(result.kept), 3);
  if (stats != nullptr) {
    *stats = result;
  }
  return out;
}

}  // namespace hexguide
