#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "hexguide/ground_reference.hpp"

namespace hexguide {
namespace {

// The exact envelope min_j (z_j + slope |p - p_j|) by brute force over the seeded cells.
float brute(const std::vector<std::array<double, 3>>& seeds, double x, double y, double slope) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& s : seeds) {
    best = std::min(best, s[2] + slope * std::hypot(x - s[0], y - s[1]));
  }
  return static_cast<float>(best);
}

TEST(GroundReference, ChamferEnvelopeBracketsTheExactCone) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Index n = 20 + static_cast<Eigen::Index>(40 * unit(rng));
    const double cell = 0.1;
    const double slope = 0.05 + 0.2 * unit(rng);
    GroundReference ref;
    ref.reset(n, n, cell);
    std::vector<std::array<double, 3>> seeds;
    const int count = 1 + static_cast<int>(30 * unit(rng));
    for (int k = 0; k < count; ++k) {
      const auto ix = static_cast<Eigen::Index>(n * unit(rng));
      const auto iy = static_cast<Eigen::Index>(n * unit(rng));
      const auto z = static_cast<float>(unit(rng) - 0.5);
      ref.add(ix, iy, z);
      seeds.push_back({static_cast<double>(ix) * cell, static_cast<double>(iy) * cell, z});
    }
    ref.solve(slope);
    for (Eigen::Index iy = 0; iy < n; ++iy) {
      for (Eigen::Index ix = 0; ix < n; ++ix) {
        const double x = static_cast<double>(ix) * cell;
        const double y = static_cast<double>(iy) * cell;
        const float exact = brute(seeds, x, y, slope);
        const float got = ref.at(ix, iy);
        // The 8-neighbour chamfer distance is never shorter than the Euclidean one and at
        // most 8.3 % longer, so the envelope is never below the exact cone: ramps up to the
        // slope are never read as steps.
        EXPECT_GE(got, exact - 1e-5f) << trial;
        double farthest = 0.0;
        for (const auto& s : seeds) {
          farthest = std::max(farthest, std::hypot(x - s[0], y - s[1]));
        }
        EXPECT_LE(got, exact + static_cast<float>(0.083 * slope * farthest) + 1e-5f) << trial;
      }
    }
  }
}

TEST(GroundReference, APlaneOfTheSlopeIsItsOwnEnvelope) {
  // Seeds on a plane sloping at exactly the envelope's slope along an axis.
  GroundReference ref;
  const Eigen::Index n = 30;
  ref.reset(n, n, 0.1);
  for (Eigen::Index iy = 0; iy < n; ++iy) {
    for (Eigen::Index ix = 0; ix < n; ++ix) {
      ref.add(ix, iy, static_cast<float>(0.09 * 0.1 * static_cast<double>(ix)));
    }
  }
  ref.solve(0.09);
  for (Eigen::Index iy = 0; iy < n; ++iy) {
    for (Eigen::Index ix = 0; ix < n; ++ix) {
      EXPECT_NEAR(ref.at(ix, iy), 0.009 * static_cast<double>(ix), 1e-5);
      EXPECT_NEAR(ref.lowest(ix, iy), 0.009 * static_cast<double>(ix), 1e-6);
    }
  }
}

TEST(GroundReference, RejectsBadArguments) {
  GroundReference ref;
  EXPECT_THROW(ref.reset(0, 3, 0.1), std::invalid_argument);
  EXPECT_THROW(ref.reset(3, 3, 0.0), std::invalid_argument);
  ref.reset(3, 3, 0.1);
  EXPECT_THROW(ref.solve(-1.0), std::invalid_argument);
  EXPECT_THROW(ref.solve(std::nan("")), std::invalid_argument);
}

}  // namespace
}  // namespace hexguide
