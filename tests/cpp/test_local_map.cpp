#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <vector>

#include "hexguide/local_map.hpp"

namespace hexguide {
namespace {

constexpr double kPi = 3.14159265358979323846;
using Surface = std::function<double(double, double)>;

// A 32-beam scan (-16 to +15 degrees, 0.25 degree azimuth) from a sensor 0.5 m above the
// ground below (sx, sy), marched against a height field in 1 cm steps; z is measured from the
// ground below the sensor. Rays that meet nothing within 12 m are skipped.
std::vector<float> scan(const Surface& ground, double sx = 0.0, double sy = 0.0, double noise = 0.0,
                        unsigned seed = 1) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double base = ground(sx, sy);
  const double h = 0.5 + base;
  std::vector<float> xyz;
  for (int a = 0; a < 1440; ++a) {
    const double az = a * 2.0 * kPi / 1440;
    for (int e = -16; e <= 15; ++e) {
      const double el = e * kPi / 180.0;
      const double dx = std::cos(el) * std::cos(az);
      const double dy = std::cos(el) * std::sin(az);
      const double dz = std::sin(el);
      for (double t = 0.3; t < 12.0; t += 0.01) {
        const double x = sx + t * dx;
        const double y = sy + t * dy;
        const double z = h + t * dz;
        if (z <= ground(x, y)) {
          const double r = t + noise * gauss(rng);
          xyz.push_back(static_cast<float>(sx + r * dx));
          xyz.push_back(static_cast<float>(sy + r * dy));
          xyz.push_back(static_cast<float>(h + r * dz - base));
          break;
        }
      }
    }
  }
  return xyz;
}

LocalMapConfig config() {
  LocalMapConfig c;
  c.size = 12.0;
  c.resolution = 0.05;
  return c;
}

// World (x, y) of the centres of the obstacle cells.
std::vector<std::pair<double, double>> obstacles(const LocalMap& map) {
  std::vector<std::pair<double, double>> out;
  const GridGeometry& g = map.geometry();
  for (const std::int32_t cell : map.obstacle_cells()) {
    out.emplace_back(g.origin_x + (cell % map.cells_per_side() + 0.5) * g.resolution,
                     g.origin_y + (cell / map.cells_per_side() + 0.5) * g.resolution);
  }
  return out;
}

TEST(LocalMap, RampsOfOneInTwelveAndRoughGroundAreNotObstacles) {
  const Surface ramp_up = [](double x, double) { return x > 1.5 ? (x - 1.5) / 12.0 : 0.0; };
  const Surface ramp_down = [](double x, double) { return x > 1.5 ? -(x - 1.5) / 12.0 : 0.0; };
  const Surface tilted = [](double x, double y) { return (0.8 * x + 0.6 * y) / 12.0; };
  const Surface rough = [](double x, double y) {
    return 0.01 * std::sin(7.0 * x + 1.0) + 0.01 * std::sin(5.0 * y - 2.0 * x);
  };
  for (const Surface& ground : {ramp_up, ramp_down, tilted, rough}) {
    LocalMap map(config());
    for (int k = 0; k < 8; ++k) {
      const auto xyz = scan(ground, 0.06 * k, 0.0, 0.01, k + 1);
      map.update(xyz.data(), xyz.size() / 3, 0.06 * k, 0.0);
    }
    EXPECT_EQ(map.obstacle_cells().size(), 0u);
  }
}

TEST(LocalMap, ACurbOfTenCentimetresIsAnObstacleAlongItsEdge) {
  // The street at z = 0, a raised sidewalk from x = 2.5 on.
  const Surface curb = [](double x, double) { return x >= 2.5 ? 0.10 : 0.0; };
  LocalMap map(config());
  for (int k = 0; k < 6; ++k) {
    const auto xyz = scan(curb, 0.06 * k, 0.0, 0.005, k + 1);
    map.update(xyz.data(), xyz.size() / 3, 0.06 * k, 0.0);
  }
  int at_edge = 0;
  int elsewhere = 0;
  for (const auto& [x, y] : obstacles(map)) {
    if (std::fabs(y) > 1.5) {
      continue;  // the edge straight ahead
    }
    // The edge band: edge_reach (0.2 m) from the street, rounded to the ground reference's
    // 0.1 m cells.
    (std::fabs(x - 2.5) <= 0.3 ? at_edge : elsewhere) += 1;
  }
  EXPECT_GT(at_edge, 40);  // along 3 m of edge
  EXPECT_EQ(elsewhere, 0);
}

TEST(LocalMap, ADropOffsLipIsMarkedAndThePlatformIsNot) {
  // The robot's level ends at x = 2; beyond it the ground is 0.2 m lower.
  const Surface drop = [](double x, double) { return x > 2.0 ? -0.2 : 0.0; };
  LocalMap map(config());
  const auto xyz = scan(drop);
  map.update(xyz.data(), xyz.size() / 3, 0.0, 0.0);
  int lip = 0;
  int platform = 0;
  for (const auto& [x, y] : obstacles(map)) {
    if (std::fabs(y) > 1.0) {
      continue;
    }
    lip += x > 1.7 && x < 2.5 ? 1 : 0;
    platform += x < 1.6 ? 1 : 0;
  }
  EXPECT_GT(lip, 30);
  EXPECT_EQ(platform, 0);
}

TEST(LocalMap, ARaisedTopsLastReturnIsMarkedWhenTheRayBeyondMeetsNothing) {
  // A strip 0.25 m high from x = 4 to 5.2 m. Only the -3 degree ring reaches its top (at 4.77 m,
  // 0.43 m from the far edge: a step above the reference, too far from the street for the edge
  // rule); the -2 degree ring passes over the far edge and comes down beyond the crop, as the
  // stage's crop (the window and 1.5 m beyond) cuts it.
  const Surface strip = [](double x, double) { return x >= 4.0 && x <= 5.2 ? 0.25 : 0.0; };
  const auto all = scan(strip);
  std::vector<float> xyz;
  for (std::size_t i = 0; i < all.size(); i += 3) {
    if (std::fabs(all[i]) < 7.5 && std::fabs(all[i + 1]) < 7.5) {
      xyz.insert(xyz.end(), all.begin() + static_cast<std::ptrdiff_t>(i),
                 all.begin() + static_cast<std::ptrdiff_t>(i) + 3);
    }
  }
  LocalMap map(config());
  map.update(xyz.data(), xyz.size() / 3, 0.0, 0.0);
  int far_top = 0;
  int beyond = 0;
  for (const auto& [x, y] : obstacles(map)) {
    if (std::fabs(y) > 1.0) {
      continue;
    }
    far_top += x > 4.6 && x < 5.0 ? 1 : 0;
    beyond += x > 5.3 ? 1 : 0;  // the street behind is never marked by this rule
  }
  EXPECT_GT(far_top, 20);  // the ring along 2 m of the strip
  EXPECT_EQ(beyond, 0);
}

// Heights above the ground reference of the cells with a return within `reach` of (x, y).
std::vector<float> heights_near(const LocalMap& map, double x, double y, double reach) {
  std::vector<float> out;
  const GridGeometry& g = map.geometry();
  const Eigen::Index n = map.cells_per_side();
  for (Eigen::Index iy = 0; iy < n; ++iy) {
    for (Eigen::Index ix = 0; ix < n; ++ix) {
      const float h = map.height()[iy * n + ix];
      const double cx = g.origin_x + (static_cast<double>(ix) + 0.5) * g.resolution;
      const double cy = g.origin_y + (static_cast<double>(iy) + 0.5) * g.resolution;
      if (std::isfinite(h) && std::hypot(cx - x, cy - y) <= reach) {
        out.push_back(h);
      }
    }
  }
  return out;
}

TEST(LocalMap, TheRememberedGroundStaysLevelOnAPlaneWalkedDown) {
  // A 1:12 plane walked down at 0.5 m/s for 2 s. The rings move with the robot, so within a
  // coarse cell of the ground memory the newest returns lie further down the slope than the
  // remembered ones: re-levelled coarse cell by coarse cell, the memory read the true 4.2 mm
  // shift a scan more than 1.2 mm short and sank scan after scan (that re-levelling fails the
  // shift's check below). Compared fine cell by fine cell the shift is read within a
  // millimetre; the heights above the reference are then the plane's rise within a coarse cell
  // of the reference (up to 1.8 cm in a single scan) and stay under 3 cm after twenty scans.
  const Surface plane = [](double x, double) { return x / 12.0; };
  LocalMap map(config());
  double worst = 0.0;
  for (int k = 0; k < 20; ++k) {
    const double x = -0.05 * k;
    const auto xyz = scan(plane, x, 0.0, 0.005, k + 1);
    const LocalMapStats stats = map.update(xyz.data(), xyz.size() / 3, x, 0.0);
    if (k > 0) {
      // Each step down lifts every remembered height by 0.05 / 12 in the robot's frame.
      EXPECT_NEAR(stats.ground_offset, 0.05 / 12.0, 0.0012) << "scan " << k;
    }
    auto h = heights_near(map, x, 0.0, 5.0);
    ASSERT_GT(h.size(), 1000u);
    const auto at = h.begin() + static_cast<std::ptrdiff_t>(0.99 * static_cast<double>(h.size()));
    std::nth_element(h.begin(), at, h.end());
    worst = std::max(worst, static_cast<double>(*at));
  }
  EXPECT_LT(worst, 0.03);
  EXPECT_EQ(map.obstacle_cells().size(), 0u);
}

TEST(LocalMap, ADropOffsLipIsMarkedAsTheRobotWalksTowardsItFromBeyondThreeMetres) {
  // A 0.16 m drop 3.8 m ahead (3.25 m at the end), walked towards at 0.5 m/s. The ring that
  // passes over the lip comes down on the lower ground about 1.3 m beyond it, where ground
  // falling at max_slope could have hidden it; the lower ground the earlier scans saw sets the
  // reference 0.04-0.07 m below the lip: more than the ground's roughness allows, less than a
  // step. Judged against step_height, as before, no cell of this lip was marked (nor of a
  // 0.12 m drop 3.4 m ahead, nor of a 0.2 m one 3.8-4.6 m ahead).
  const Surface drop = [](double x, double) { return x > 3.8 ? -0.16 : 0.0; };
  LocalMap map(config());
  for (int k = 0; k < 12; ++k) {
    const double x = 0.05 * k;
    const auto xyz = scan(drop, x, 0.0, 0.005, k + 1);
    map.update(xyz.data(), xyz.size() / 3, x, 0.0);
  }
  int lip = 0;
  int platform = 0;
  for (const auto& [x, y] : obstacles(map)) {
    if (std::fabs(y) > 1.0) {
      continue;
    }
    lip += x > 3.5 && x < 3.85 ? 1 : 0;
    platform += x < 3.3 ? 1 : 0;
  }
  EXPECT_GT(lip, 60);  // 138 cells along 2 m of the edge
  EXPECT_EQ(platform, 0);
}

TEST(LocalMap, ALowCurbReachedByOneRingPairIsAStepUpWithinTheRoughnessOfTheGround) {
  // A 0.1 m strip 0.6 m wide, 5.5 m ahead (4.95 m at the end), where the rings are 0.55 m
  // apart: the strip stands above the street's last return by less than step_height +
  // max_slope * 0.55 (0.12 m), more than the roughness + max_slope * 0.55 (0.09 m) that ground
  // may rise over that reach. Judged against step_height, as before, no cell of it was marked.
  const Surface curb = [](double x, double) { return x >= 5.5 && x <= 6.1 ? 0.10 : 0.0; };
  LocalMap map(config());
  for (int k = 0; k < 12; ++k) {
    const double x = 0.05 * k;
    const auto xyz = scan(curb, x, 0.0, 0.005, k + 1);
    map.update(xyz.data(), xyz.size() / 3, x, 0.0);
  }
  int edge = 0;
  int elsewhere = 0;
  for (const auto& [x, y] : obstacles(map)) {
    if (std::fabs(y) > 1.0) {
      continue;
    }
    (std::fabs(x - 5.5) < 0.2 ? edge : elsewhere) += 1;
  }
  EXPECT_GT(edge, 15);  // 30 cells along 2 m of the edge
  EXPECT_EQ(elsewhere, 0);
}

TEST(LocalMap, StaticCellsAreRememberedAndClearedByRaysThatPassThrough) {
  const Surface flat = [](double, double) { return 0.0; };
  // A 20 cm box 2 m ahead, seen in three scans (a cell is remembered from its third).
  const Surface box = [](double x, double y) {
    return std::fabs(x - 2.0) < 0.1 && std::fabs(y) < 0.1 ? 0.2 : 0.0;
  };
  LocalMapConfig cfg = config();
  LocalMap map(cfg);
  for (int k = 0; k < 3; ++k) {
    const auto xyz = scan(box);
    map.update(xyz.data(), xyz.size() / 3, 0.0, 0.0);
  }
  const std::size_t seen = map.obstacle_cells().size();
  ASSERT_GT(seen, 3u);
  // Static structure once structure_scans scans have seen it, and then every cell of the box.
  EXPECT_TRUE(map.structure_cells().empty());
  for (int k = 3; k < cfg.structure_scans; ++k) {
    const auto xyz = scan(box);
    map.update(xyz.data(), xyz.size() / 3, 0.0, 0.0);
    EXPECT_EQ(map.obstacle_cells().size(), seen) << "scan " << k;
    EXPECT_EQ(map.structure_cells().size(), k + 1 < cfg.structure_scans ? 0u : seen)
        << "scan " << k;
  }
  // A scan with no returns there at all (blocked by a dropout): the box is remembered.
  auto xyz = scan(box);
  std::vector<float> blind;
  for (std::size_t i = 0; i < xyz.size(); i += 3) {
    if (std::hypot(xyz[i] - 2.0, xyz[i + 1]) > 0.6 &&
        std::fabs(std::atan2(xyz[i + 1], xyz[i])) > 0.2) {
      blind.insert(blind.end(), {xyz[i], xyz[i + 1], xyz[i + 2]});
    }
  }
  map.update(blind.data(), blind.size() / 3, 0.0, 0.0);
  EXPECT_EQ(map.obstacle_cells().size(), seen);
  EXPECT_EQ(map.structure_cells().size(), seen);
  // The box is gone and rays reach the ground beyond it: cleared within two scans.
  for (int k = 0; k < 2; ++k) {
    xyz = scan(flat);
    map.update(xyz.data(), xyz.size() / 3, 0.0, 0.0);
  }
  EXPECT_EQ(map.obstacle_cells().size(), 0u);
  EXPECT_EQ(map.structure_cells().size(), 0u);
}

TEST(LocalMap, SomethingThatMovesIntoSpaceJustSeenFreeIsNotRemembered) {
  // A 1 m tall post walking at 1.5 m/s across the view, 3 m ahead.
  LocalMap map(config());
  for (int k = 0; k < 10; ++k) {
    const double py = -1.5 + 0.15 * k;
    const Surface post = [py](double x, double y) {
      return std::hypot(x - 3.0, y - py) < 0.2 ? 1.0 : 0.0;
    };
    const auto xyz = scan(post);
    map.update(xyz.data(), xyz.size() / 3, 0.0, 0.0);
    // Only the post where it is now is an obstacle: no trail, and none of it is structure.
    for (const auto& [x, y] : obstacles(map)) {
      EXPECT_LT(std::hypot(x - 3.0, y - py), 0.35) << "scan " << k;
    }
    EXPECT_FALSE(map.obstacle_cells().empty()) << "scan " << k;
    EXPECT_TRUE(map.structure_cells().empty()) << "scan " << k;
  }
}

TEST(LocalMap, TheFootprintNeverHoldsAnObstacle) {
  const Surface bump = [](double x, double y) { return std::hypot(x, y) < 0.6 ? 0.3 : 0.0; };
  LocalMap map(config());
  const auto xyz = scan(bump);
  map.update(xyz.data(), xyz.size() / 3, 0.0, 0.0);
  for (const auto& [x, y] : obstacles(map)) {
    EXPECT_GE(std::hypot(x, y), 0.3);
  }
}

TEST(LocalMap, ValidatesItsConfiguration) {
  LocalMapConfig c = config();
  c.step_height = 0.0;
  EXPECT_THROW(LocalMap{c}, std::invalid_argument);
  c = config();
  c.tall_height = 0.01;
  EXPECT_THROW(LocalMap{c}, std::invalid_argument);
  c = config();
  c.resolution = 10.0;
  EXPECT_THROW(LocalMap{c}, std::invalid_argument);
  c = config();
  c.structure_scans = 0;
  EXPECT_THROW(LocalMap{c}, std::invalid_argument);
  LocalMap map(config());
  EXPECT_THROW(map.update(nullptr, 3, 0.0, 0.0), std::invalid_argument);
  EXPECT_THROW(map.update(nullptr, 0, std::nan(""), 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace hexguide
