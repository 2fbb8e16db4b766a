#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

#include "hexguide/point_cloud.hpp"
#ifdef HEXGUIDE_WITH_PCL
#include "hexguide/pcl_adapter.hpp"
#endif

namespace {

using hexguide::CropBox;
using hexguide::CropStats;
using hexguide::PointMatrixF;
using hexguide::Pose2D;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr double kPi = 3.14159265358979323846;
constexpr float kInf = std::numeric_limits<float>::infinity();

PointMatrixF random_points(int n, unsigned seed, float extent) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> xy(-extent, extent);
  std::uniform_real_distribution<float> z(-1.0f, 3.0f);
  PointMatrixF points(n, 3);
  for (int i = 0; i < n; ++i) {
    points.row(i) << xy(rng), xy(rng), z(rng);
  }
  return points;
}

// The same crop written as directly as possible, as the reference.
std::vector<Eigen::Vector3d> reference_crop(const PointMatrixF& points, const Pose2D& pose,
                                            const CropBox& box, CropStats& stats) {
  std::vector<Eigen::Vector3d> kept;
  stats = CropStats{};
  stats.input = static_cast<std::size_t>(points.rows());
  const Eigen::Rotation2Dd rotation(pose.theta);
  const double half = box.size / 2.0;
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    const Eigen::Vector3d p = points.row(i).cast<double>().transpose();
    if (!p.allFinite()) {
      ++stats.non_finite;
      continue;
    }
    const Eigen::Vector2d offset = rotation * p.head<2>();
    const Eigen::Vector2d world = offset + Eigen::Vector2d(pose.x, pose.y);
    const bool inside =
        offset.x() >= box.center_x - half - pose.x && offset.x() < box.center_x + half - pose.x &&
        offset.y() >= box.center_y - half - pose.y && offset.y() < box.center_y + half - pose.y &&
        p.z() >= box.z_min && p.z() <= box.z_max;
    if (inside) {
      kept.emplace_back(world.x(), world.y(), p.z());
    } else {
      ++stats.outside;
    }
  }
  stats.kept = kept.size();
  return kept;
}

TEST(CropToWorld, MatchesReferenceOnRandomPointsWithNoReturns) {
  PointMatrixF points = random_points(5000, 7, 12.0f);
  for (int i = 0; i < 5000; i += 37) points(i, i % 3) = kNaN;
  for (int i = 5; i < 5000; i += 101) points(i, (i + 1) % 3) = -kInf;
  const Pose2D pose{1.5, -2.0, 0.7};
  CropBox box;
  box.center_x = 1.5;
  box.center_y = -2.0;
  box.size = 15.0;
  box.z_min = -0.2;
  box.z_max = 2.0;

  CropStats expected_stats;
  const auto expected = reference_crop(points, pose, box, expected_stats);
  CropStats stats;
  const PointMatrixF kept = hexguide::crop_to_world(points, pose, box, &stats);

  EXPECT_EQ(stats.input, expected_stats.input);
  EXPECT_EQ(stats.non_finite, expected_stats.non_finite);
  EXPECT_EQ(stats.outside, expected_stats.outside);
  EXPECT_EQ(stats.kept, expected_stats.kept);
  EXPECT_EQ(stats.input, stats.non_finite + stats.outside + stats.kept);
  EXPECT_GT(stats.non_finite, 100u);
  EXPECT_GT(stats.outside, 500u);
  ASSERT_EQ(static_cast<std::size_t>(kept.rows()), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const auto row = static_cast<Eigen::Index>(i);
    EXPECT_NEAR(kept(row, 0), expected[i].x(), 1e-5);
    EXPECT_NEAR(kept(row, 1), expected[i].y(), 1e-5);
    EXPECT_EQ(kept(row, 2), static_cast<float>(expected[i].z()));
  }
}

TEST(CropToWorld, RotatesBodyFrameIntoWorldFrame) {
  PointMatrixF points(2, 3);
  points << 1.0f, 0.0f, 0.3f,  // one metre ahead of the robot
      0.0f, 2.0f, 0.1f;        // two metres to its left
  const Pose2D pose{10.0, 20.0, kPi / 2.0};
  CropBox box;
  box.center_x = 10.0;
  box.center_y = 20.0;
  CropStats stats;
  const PointMatrixF world = hexguide::crop_to_world(points, pose, box, &stats);
  ASSERT_EQ(stats.kept, 2u);
  EXPECT_NEAR(world(0, 0), 10.0, 1e-5);
  EXPECT_NEAR(world(0, 1), 21.0, 1e-5);
  EXPECT_NEAR(world(1, 0), 8.0, 1e-5);
  EXPECT_NEAR(world(1, 1), 20.0, 1e-5);
  EXPECT_FLOAT_EQ(world(0, 2), 0.3f);
}

TEST(CropToWorld, WindowIsHalfOpenAndBandIsClosed) {
  PointMatrixF points(6, 3);
  points << -1.0f, 0.0f, 0.0f,  // on the low x edge: kept
      1.0f, 0.0f, 0.0f,         // on the high x edge: dropped
      0.0f, -1.0f, 0.0f,        // low y edge: kept
      0.0f, 1.0f, 0.0f,         // high y edge: dropped
      0.0f, 0.0f, 0.5f,         // on z_max: kept
      0.0f, 0.0f, -0.5f;        // on z_min: kept
  CropBox box;
  box.size = 2.0;
  box.z_min = -0.5;
  box.z_max = 0.5;
  CropStats stats;
  const PointMatrixF kept = hexguide::crop_to_world(points, Pose2D{}, box, &stats);
  EXPECT_EQ(stats.kept, 4u);
  EXPECT_EQ(stats.outside, 2u);
  EXPECT_FLOAT_EQ(kept(0, 0), -1.0f);
  EXPECT_FLOAT_EQ(kept(1, 1), -1.0f);
}

TEST(CropToWorld, DoubleInputAgreesWithFloatInput) {
  const PointMatrixF points = random_points(2000, 3, 10.0f);
  const hexguide::PointMatrix<double> points_d = points.cast<double>();
  const Pose2D pose{0.3, 0.2, -2.0};
  CropBox box;
  box.center_x = 0.3;
  box.center_y = 0.2;
  PointMatrixF out_f(points.rows(), 3);
  PointMatrixF out_d(points.rows(), 3);
  const CropStats sf = hexguide::crop_to_world(points, pose, box, out_f);
  const CropStats sd = hexguide::crop_to_world(points_d, pose, box, out_d);
  ASSERT_EQ(sf.kept, sd.kept);
  const auto kept = static_cast<Eigen::Index>(sf.kept);
  EXPECT_TRUE(out_f.topRows(kept).isApprox(out_d.topRows(kept), 1e-6f));
}

TEST(CropToWorld, StridedViewsInAndOutMatchPackedArrays) {
  const PointMatrixF points = random_points(500, 4, 10.0f);
  using Wide = Eigen::Matrix<float, Eigen::Dynamic, 5, Eigen::RowMajor>;
  Wide wide_in = Wide::Constant(points.rows(), 5, kNaN);
  wide_in.leftCols<3>() = points;
  const Pose2D pose{1.0, -0.5, 0.7};
  CropBox box;
  box.center_x = 1.0;
  box.center_y = -0.5;
  box.size = 12.0;
  PointMatrixF packed_out(points.rows(), 3);
  const CropStats packed = hexguide::crop_to_world(points, pose, box, packed_out);
  Wide wide_out = Wide::Constant(points.rows(), 5, -7.0f);
  const hexguide::ConstPointsRef<float> view_in = wide_in.leftCols<3>();
  ASSERT_EQ(view_in.outerStride(), 5);  // a view, not a packed copy
  const CropStats strided = hexguide::crop_to_world(view_in, pose, box, wide_out.leftCols<3>());
  ASSERT_EQ(strided.kept, packed.kept);
  ASSERT_GT(packed.kept, 0u);
  EXPECT_EQ(strided.non_finite, packed.non_finite);
  const auto kept = static_cast<Eigen::Index>(packed.kept);
  EXPECT_EQ(wide_out.leftCols<3>().topRows(kept), packed_out.topRows(kept));
  // Nothing outside the written rows and columns is touched.
  EXPECT_TRUE((wide_out.rightCols<2>().array() == -7.0f).all());
  EXPECT_TRUE((wide_out.bottomRows(points.rows() - kept).array() == -7.0f).all());
}

TEST(CropToWorld, EmptyInputGivesEmptyOutput) {
  const PointMatrixF points(0, 3);
  CropStats stats;
  const PointMatrixF kept = hexguide::crop_to_world(points, Pose2D{}, CropBox{}, &stats);
  EXPECT_EQ(kept.rows(), 0);
  EXPECT_EQ(stats.input, 0u);
}

TEST(CropToWorld, RejectsBadBoxPoseAndOutput) {
  const PointMatrixF points = random_points(10, 1, 1.0f);
  CropBox box;
  box.size = 0.0;
  EXPECT_THROW(hexguide::crop_to_world(points, Pose2D{}, box), std::invalid_argument);
  box = CropBox{};
  box.z_min = 1.0;
  box.z_max = 0.0;
  EXPECT_THROW(hexguide::crop_to_world(points, Pose2D{}, box), std::invalid_argument);
  box = CropBox{};
  EXPECT_THROW(hexguide::crop_to_world(points, Pose2D{0.0, std::nan(""), 0.0}, box),
               std::invalid_argument);
  PointMatrixF small(5, 3);
  EXPECT_THROW(hexguide::crop_to_world(points, Pose2D{}, box, small), std::invalid_argument);
}

#ifdef HEXGUIDE_WITH_PCL

TEST(PclAdapter, CropAndAccumulateAgreeWithArrayForms) {
  PointMatrixF points = random_points(3000, 11, 9.0f);
  for (int i = 0; i < 3000; i += 50) points(i, 0) = kNaN;
  const hexguide::PclCloud cloud = hexguide::to_pcl(points);
  EXPECT_FALSE(cloud.is_dense);
  const Pose2D pose{-1.0, 2.0, 0.4};
  CropBox box;
  box.center_x = -1.0;
  box.center_y = 2.0;
  CropStats array_stats;
  const PointMatrixF expected = hexguide::crop_to_world(points, pose, box, &array_stats);
  hexguide::PclCloud cropped;
  const CropStats stats = hexguide::crop_to_world(cloud, pose, box, cropped);
  EXPECT_EQ(stats.kept, array_stats.kept);
  EXPECT_EQ(stats.non_finite, array_stats.non_finite);
  EXPECT_TRUE(cropped.is_dense);
  ASSERT_EQ(cropped.size(), array_stats.kept);
  EXPECT_TRUE(hexguide::from_pcl(cropped) == expected);

  const auto geometry = hexguide::centered_grid(-1.0, 2.0, 15.0, 0.1);
  hexguide::ElevationMatrix from_cloud(geometry.ny, geometry.nx);
  hexguide::ElevationMatrix from_array(geometry.ny, geometry.nx);
  hexguide::reset_elevation(from_cloud);
  hexguide::reset_elevation(from_array);
  const auto n_cloud = hexguide::accumulate_max(cropped, geometry, from_cloud);
  const auto n_array = hexguide::accumulate_max(expected, geometry, from_array);
  EXPECT_EQ(n_cloud, n_array);
  EXPECT_GT(n_cloud, 1000u);
  for (Eigen::Index i = 0; i < from_cloud.size(); ++i) {
    const float a = from_cloud.data()[i];
    const float b = from_array.data()[i];
    ASSERT_TRUE((std::isnan(a) && std::isnan(b)) || a == b) << "cell " << i;
  }
}

TEST(PclAdapter, VoxelDownsampleKeepsOneCentroidPerVoxel) {
  hexguide::PclCloud cloud;
  // Two points in voxel [0, 0.5)^3, one in [1.0, 1.5) x [0, 0.5) x [0, 0.5), and a no-return.
  cloud.push_back(pcl::PointXYZ(0.1f, 0.1f, 0.1f));
  cloud.push_back(pcl::PointXYZ(0.3f, 0.2f, 0.4f));
  cloud.push_back(pcl::PointXYZ(1.2f, 0.2f, 0.2f));
  cloud.push_back(pcl::PointXYZ(kNaN, 0.0f, 0.0f));
  cloud.is_dense = false;
  hexguide::PclCloud out;
  hexguide::voxel_downsample(cloud, 0.5f, out);
  ASSERT_EQ(out.size(), 2u);
  std::vector<Eigen::Vector3f> centroids;
  for (const auto& p : out.points) centroids.emplace_back(p.x, p.y, p.z);
  std::sort(centroids.begin(), centroids.end(),
            [](const Eigen::Vector3f& a, const Eigen::Vector3f& b) { return a.x() < b.x(); });
  EXPECT_TRUE(centroids[0].isApprox(Eigen::Vector3f(0.2f, 0.15f, 0.25f), 1e-5f));
  EXPECT_TRUE(centroids[1].isApprox(Eigen::Vector3f(1.2f, 0.2f, 0.2f), 1e-5f));
}

TEST(PclAdapter, VoxelDownsampleRejectsBadLeaf) {
  hexguide::PclCloud cloud;
  cloud.push_back(pcl::PointXYZ(0.0f, 0.0f, 0.0f));
  cloud.push_back(pcl::PointXYZ(100.0f, 100.0f, 10.0f));
  hexguide::PclCloud out;
  EXPECT_THROW(hexguide::voxel_downsample(cloud, 0.0f, out), std::invalid_argument);
  EXPECT_THROW(hexguide::voxel_downsample(cloud, kNaN, out), std::invalid_argument);
  EXPECT_THROW(hexguide::voxel_downsample(cloud, 1e-4f, out), std::invalid_argument);
  EXPECT_THROW(hexguide::voxel_downsample(cloud, 0.1f, cloud), std::invalid_argument);
}

// PCL's prebuilt libraries resize and free the points of the clouds hexguide passes them, and
// hexguide frees the clouds they fill, each side with its own inlined copy of Eigen's allocator.
// That is sound only if Eigen's heap blocks are plain malloc blocks here too, as in those
// libraries (built without the sanitizer, for the baseline instruction set), and if malloc's
// alignment is the one Eigen's vector loads need. A hand-aligned block (the AddressSanitizer
// build without EIGEN_MALLOC_ALREADY_ALIGNED, or a build for a wider vector unit) makes std::free
// abort here.
TEST(PclAdapter, EigenBuffersArePlainMallocBlocks) {
  for (std::size_t bytes : {16u, 24u, 100u, 4096u, 1u << 20}) {
    void* from_eigen = Eigen::internal::aligned_malloc(bytes);
    ASSERT_NE(from_eigen, nullptr);
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(from_eigen) % EIGEN_DEFAULT_ALIGN_BYTES, 0u);
    std::free(from_eigen);
    void* from_malloc = std::malloc(bytes);
    ASSERT_NE(from_malloc, nullptr);
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(from_malloc) % EIGEN_DEFAULT_ALIGN_BYTES, 0u);
    Eigen::internal::aligned_free(from_malloc);
  }
}

#endif  // HEXGUIDE_WITH_PCL

}  // namespace
