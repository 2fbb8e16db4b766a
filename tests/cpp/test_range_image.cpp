#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "hexguide/range_image.hpp"

namespace hexguide {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A scan of flat ground z = 0 seen from (0, 0, 0.5), beams every degree from -20 to 0 degrees,
// every 0.2 degrees of azimuth; returns closer than `wall` along +x stop at a wall there.
std::vector<float> ground_scan(double wall = 1e9) {
  std::vector<float> xyz;
  for (int a = 0; a < 1800; ++a) {
    const double az = a * 2.0 * kPi / 1800;
    for (int e = -20; e < 0; ++e) {
      const double el = e * kPi / 180.0;
      double r = 0.5 / std::tan(-el);
      double z = 0.0;
      const double along = std::cos(az);
      if (along > 0.0 && r * along > wall && std::fabs(std::sin(az)) < 0.5) {
        r = wall / along;
        z = 0.5 + r * std::tan(el);
      }
      xyz.push_back(static_cast<float>(r * std::cos(az)));
      xyz.push_back(static_cast<float>(r * std::sin(az)));
      xyz.push_back(static_cast<float>(z));
    }
  }
  return xyz;
}

TEST(RangeImage, FreeGroundIsSeenThroughAndAWallIsNot) {
  RangeImage image;
  auto xyz = ground_scan(3.0);
  image.build(xyz.data(), xyz.size() / 3, 0.0, 0.0, 0.5);
  ASSERT_FALSE(image.empty());
  // Behind the robot the ground is free: a column 2 m away, 2 cm to 0.5 m above the ground.
  EXPECT_TRUE(image.seen_through(-2.0, 0.0, 0.035, 0.02, 0.5, 0.1));
  // In front of the wall too; at the wall's face the rays end inside the cell.
  EXPECT_TRUE(image.seen_through(2.0, 0.0, 0.035, 0.02, 0.5, 0.1));
  EXPECT_FALSE(image.seen_through(3.0, 0.0, 0.035, 0.02, 0.5, 0.1));
  // Behind the wall nothing reached: no evidence either way.
  EXPECT_FALSE(image.seen_through(4.0, 0.0, 0.035, 0.02, 0.5, 0.1));
  // A column entirely below the rays' reach at that distance (the ground ring lands before it
  // and the next ray passes above its top) has no evidence either.
  EXPECT_FALSE(image.seen_through(-2.0, 0.0, 0.035, 0.02, 0.021, 0.1));
  // The sensor's own cell is never seen through.
  EXPECT_FALSE(image.seen_through(0.01, 0.0, 0.035, 0.02, 0.5, 0.1));
}

TEST(RangeImage, NearestReturnPerBinAndClear) {
  RangeImage image;
  std::vector<float> xyz = {2.0f, 0.0f, 0.0f, 3.0f, 0.0f, 0.0f, 1.0f, 1.0f, 0.5f};
  image.build(xyz.data(), 3, 0.0, 0.0, 0.5);
  // The two returns straight ahead have different elevations: two rows of one column.
  const int row_a = image.row_of(-0.5 / 2.0);
  const int row_b = image.row_of(-0.5 / 3.0);
  EXPECT_NE(row_a, row_b);
  int col = -1;
  for (int c = 0; c < image.layout().azimuth_bins; ++c) {
    if (image.nearest(row_a, c) >= 0) {
      col = c;
    }
  }
  ASSERT_GE(col, 0);
  EXPECT_EQ(image.nearest(row_a, col), 0);
  EXPECT_EQ(image.nearest(row_b, col), 1);
  EXPECT_FLOAT_EQ(image.range(1), 3.0f);
  image.clear();
  EXPECT_TRUE(image.empty());
  EXPECT_EQ(image.nearest(row_a, col), -1);
}

TEST(RangeImage, RejectsABadLayout) {
  RangeImageLayout layout;
  layout.azimuth_bins = 4;
  EXPECT_THROW(RangeImage{layout}, std::invalid_argument);
  layout = RangeImageLayout{};
  layout.max_tan = layout.min_tan;
  EXPECT_THROW(RangeImage{layout}, std::invalid_argument);
}

}  // namespace
}  // namespace hexguide
