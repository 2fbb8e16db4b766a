#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "hexguide/ellipse_distance.hpp"

namespace hexguide {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A point `offset` out along the outward normal at the boundary point of parameter psi is at
// exactly `offset` from the (convex) ellipse, and its nearest point's normal is that normal.
TEST(EllipseDistance, PointsOnTheOutwardNormal) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int trial = 0; trial < 20000; ++trial) {
    const double a = 0.05 + 6.0 * unit(rng);
    const double b = a * std::pow(10.0, -3.0 * unit(rng));  // axis ratios down to 1:1000
    const double theta = 2.0 * kPi * unit(rng) - kPi;
    const double psi = 2.0 * kPi * unit(rng);
    const double offset = 4.0 * unit(rng);
    const double cx = 10.0 * unit(rng) - 5.0;
    const double cy = 10.0 * unit(rng) - 5.0;
    const double c = std::cos(theta);
    const double s = std::sin(theta);
    double nx = std::cos(psi) / a;
    double ny = std::sin(psi) / b;
    const double norm = std::hypot(nx, ny);
    nx /= norm;
    ny /= norm;
    const double ex = a * std::cos(psi) + offset * nx;
    const double ey = b * std::sin(psi) + offset * ny;
    const double px = cx + c * ex - s * ey;
    const double py = cy + s * ex + c * ey;
    // either labelling of the same ellipse
    const bool swap = trial % 2 == 1;
    const EllipseDistance d = swap ? ellipse_distance(px, py, cx, cy, b, a, theta + kPi / 2)
                                   : ellipse_distance(px, py, cx, cy, a, b, theta);
    const double scale = a + offset;
    EXPECT_LE(d.distance, offset + 1e-12 * scale) << trial;
    EXPECT_NEAR(d.distance, offset, 1e-9 * scale) << trial;
    if (offset > 1e-3) {
      EXPECT_NEAR(d.normal_x, c * nx - s * ny, 1e-6) << trial;
      EXPECT_NEAR(d.normal_y, s * nx + c * ny, 1e-6) << trial;
    }
  }
}

TEST(EllipseDistance, AxesCentreAndCircle) {
  EXPECT_NEAR(ellipse_distance(5.0, 0.0, 0.0, 0.0, 2.0, 0.5, 0.0).distance, 3.0, 1e-15);
  EXPECT_NEAR(ellipse_distance(0.0, 3.0, 0.0, 0.0, 2.0, 0.5, 0.0).distance, 2.5, 1e-15);
  EXPECT_NEAR(ellipse_distance(0.0, 0.0, 0.0, 0.0, 2.0, 0.5, 0.3).distance, -0.5, 1e-15);
  const EllipseDistance circle = ellipse_distance(3.0, 4.0, 0.0, 0.0, 1.5, 1.5, 0.7);
  EXPECT_NEAR(circle.distance, 3.5, 1e-15);
  EXPECT_NEAR(circle.normal_x, 0.6, 1e-15);
  EXPECT_NEAR(circle.normal_y, 0.8, 1e-15);
  // inside on the major axis, near the centre the nearest point leaves the axis: for a = 2,
  // b = 1 and (0.5, 0) it is (2/3, sqrt(8)/3), at sqrt(1/36 + 8/9) = 0.9574
  EXPECT_NEAR(ellipse_distance(0.5, 0.0, 0.0, 0.0, 2.0, 1.0, 0.0).distance,
              -std::sqrt(1.0 / 36.0 + 8.0 / 9.0), 1e-12);
  // beyond the evolute's cusp (a - b^2/a = 1.5) the vertex is nearest
  EXPECT_NEAR(ellipse_distance(1.7, 0.0, 0.0, 0.0, 2.0, 1.0, 0.0).distance, -0.3, 1e-12);
}

}  // namespace
}  // namespace hexguide
