// The local obstacle map of the perception front end: one update per LiDAR scan turns the
// scan's world-frame points into the obstacle cells the clustering reads.
//
// The defaults of these fields are written here only: hexguide.PerceptionConfig reads them
// through the bindings.
//
// Per scan:
//   1. Elevation: the highest and lowest return of the newest scan per cell.
//   2. Ground: the reference below every cell, the lower envelope of cones of slope
//      `max_slope` on the lowest returns (hexguide/ground_reference.hpp), so that ramps up to
//      that slope and rough ground are not obstacles. It is built on the coarse cells of
//      `ground_cell` from the newest scan and the ground seen in the last `ground_scans` scans
//      (hexguide/ground_memory.hpp: world cells, so the robot's motion is compensated,
//      re-levelled against the newest scan because z is measured from the ground below the
//      robot, which rises and falls as it walks a slope).
//   3. Obstacles: a cell whose returns span more than `step_height` (an upright surface), or
//      whose highest return stands more than `tall_height` above the ground reference, or more
//      than `step_height` above it at the edge of the known ground (a cell within `edge_reach`
//      of lower ground or of ground never seen). A curb's face and top stand above the street
//      next to them, a drop-off's lip above the lower ground beyond its shadow; the middle of a
//      platform, whose every neighbour is platform, is not an obstacle however far below the
//      ground beyond its edge lies.
//   4. Memory: obstacle cells of earlier scans stay, in world cells, until a later scan sees
//      their ground or its rays pass through them below their top (hexguide/range_image.hpp),
//      they leave the window, or they have not been seen for `memory_scans` scans. A new
//      obstacle cell is only remembered once three scans have seen it and none of the last
//      `free_scans` scans saw through it: a pedestrian walks into space that was just seen
//      free and moves on before a cell is seen twice, so moving things are obstacles in the scan
//      that sees them and leave no trail, while sparse returns of static things (a wall at a
//      grazing angle, a distant curb) accumulate.
// The robot's own footprint (a disc of `footprint_radius`, grown by half a cell diagonal) never
// holds an obstacle cell.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "hexguide/elevation_grid.hpp"
#include "hexguide/ground_memory.hpp"
#include "hexguide/ground_reference.hpp"
#include "hexguide/point_cloud.hpp"
#include "hexguide/range_image.hpp"

namespace hexguide {

struct LocalMapConfig {
  double size = CropBox{}.size;   // m, side of the square window
  double resolution = 0.05;       // m, cell side
  double sensor_height = 0.5;     // m, the LiDAR above the ground below the robot
  double step_height = 0.07;      // m, a step above the local ground reference
  double tall_height = 0.35;      // m, an obstacle above the ground reference anywhere
  double edge_reach = 0.2;        // m, how near lower or unseen ground a step must be
  double max_slope = 0.09;        // m/m, steepest ground (ramps of 1:12 are 0.083)
  double roughness = 0.04;        // m, peak to peak of rough ground (+-2 cm)
  double ground_cell = 0.15;      // m, cell of the ground reference (a multiple of resolution)
  int ground_scans = 20;          // scans the ground of a coarse cell is remembered for
  int memory_scans = 300;         // an obstacle cell not seen for this many scans is forgotten;
                                  // 0: no memory
  int free_scans = 5;             // earlier scans that must not have seen through a new cell
  int structure_scans = 10;       // scans that must have seen a remembered cell as an obstacle
                                  // before it is static structure (at least three)
  double clear_margin = 0.1;      // m a ray must reach beyond a cell's far side to clear it
  double footprint_radius = 0.3;  // m, the robot's own footprint: never an obstacle
  double edge_margin = 1.5;       // m beyond the window: returns farther out only clear the map
                                  // (free-space evidence) and take no part in the ray edges

  // Throws std::invalid_argument naming the first bad field.
  void validate() const;
};

struct LocalMapStats {
  std::size_t known_cells = 0;      // cells with a return of the newest scan
  std::size_t obstacle_cells = 0;   // cells of the binary grid
  std::size_t ground_records = 0;   // remembered ground cells (coarse) used this scan
  std::size_t remembered = 0;       // remembered obstacle cells after this scan
  std::size_t structure_cells = 0;  // obstacle cells of the binary grid that are structure
  std::size_t remembered_new = 0;   // of which added by this scan
  std::size_t cleared = 0;          // remembered cells this scan's rays passed through
  std::size_t refused_moving = 0;   // new obstacle cells seen through by an earlier scan
  std::size_t footprint_cells = 0;  // obstacle cells left out in the robot's footprint
  std::size_t ray_edge_cells = 0;   // steps and drop-off lips found along the rays
  double ground_offset = 0.0;       // re-levelling of the remembered ground this scan (m)
};

class LocalMap {
 public:
  explicit LocalMap(const LocalMapConfig& config);

  // Forgets the remembered ground and obstacles (after a relocalisation or a pose jump).
  void reset();

  // One scan: `n` world-frame points (x, y, z at xyz[3 i + 0..2], z measured from the ground
  // below the robot) seen by the sensor above the robot's position (robot_x, robot_y).
  LocalMapStats update(const float* xyz, std::size_t n, double robot_x, double robot_y);

  const LocalMapConfig& config() const { return config_; }
  const GridGeometry& geometry() const { return geometry_; }
  Eigen::Index cells_per_side() const { return n_; }
  // Row-major n x n grids of the last update: highest return (NaN unknown), height above the
  // ground reference (NaN unknown), and the obstacle cells (0/1).
  const float* elevation() const { return zmax_.data(); }
  const float* height() const { return height_.data(); }
  const std::uint8_t* binary() const { return binary_.data(); }
  // Flat indices of the obstacle cells of the last update.
  const std::vector<std::int32_t>& obstacle_cells() const { return obstacles_; }
  // Those of them the newest scan shows to be obstacles within their own cell: returns spanning
  // more than step_height (an upright surface) or standing more than tall_height above the
  // ground reference. Sparse as they may be, they are no rough-ground noise.
  const std::vector<std::int32_t>& certain_cells() const { return certain_; }
  // Those of them that are static structure: remembered cells that `structure_scans` scans or
  // more have seen as obstacles (a second at 10 Hz) and none saw through when they were new.
  // They stand still, so the planner can take them as they are; the rest (what moved in, what
  // is too new to tell, and a walker's surface that lingers in a cell for a few scans) is for
  // the tracker to follow.
  const std::vector<std::int32_t>& structure_cells() const { return structure_; }

 private:
  struct GroundRecord {
    std::int32_t cx;  // world lattice cell of the ground reference
    std::int32_t cy;
    float z;  // lowest ground return in it
  };
  struct Remembered {
    std::int32_t gx;
    std::int32_t gy;
    float height;  // above the ground reference when last seen
    std::int64_t seen;
    std::int32_t hits;  // scans that saw it as an obstacle; remembered from three on
  };

  void clear_last();
  // Row and column of a flat cell index without an integer division.
  void locate(std::int32_t cell, Eigen::Index& ix, Eigen::Index& iy) const {
    iy = static_cast<Eigen::Index>((static_cast<double>(cell) + 0.5) * inv_n_);
    ix = cell - iy * n_;
  }
  bool in_footprint(Eigen::Index ix, Eigen::Index iy) const;
  // Makes the free cell an obstacle cell, unless it lies in the footprint (counted, false).
  bool occupy(std::int32_t cell, Eigen::Index ix, Eigen::Index iy, LocalMapStats& stats);
  double centre_x(Eigen::Index ix) const;
  double centre_y(Eigen::Index iy) const;
  float ground_at(std::int32_t cell, Eigen::Index ix, Eigen::Index iy) const;
  void place_reference();
  void near_lowest();
  void ray_edges(const float* xyz, LocalMapStats& stats);
  void mark(double x, double y, float height, LocalMapStats& stats);
  // Whether a return lies on a surface one could walk on: its cell holds no upright surface
  // and it is not higher than tall_height above the ground reference.
  bool walkable(double x, double y, double z) const;
  // Height of a point above the ground reference of its cell (0 outside the window).
  double above_ground(double x, double y, double z) const;

  LocalMapConfig config_;
  Eigen::Index n_ = 0;
  GridGeometry geometry_;
  std::int64_t origin_ix_ = 0;  // the grid's outer corner in world lattice cells
  std::int64_t origin_iy_ = 0;
  double robot_x_ = 0.0;
  double robot_y_ = 0.0;
  std::int64_t scan_ = 0;
  int coarse_ = 1;  // fine cells per ground-reference cell
  double inv_n_ = 1.0;
  std::int64_t coarse_x0_ = 0;  // the ground reference's first cell in the world lattice
  std::int64_t coarse_y0_ = 0;
  Eigen::Index nc_ = 1;
  std::vector<std::int32_t> coarse_col_;  // fine column -> ground-reference column
  std::vector<std::int32_t> coarse_row_;  // fine row -> ground-reference row
  std::vector<float> coarse_ground_;      // per ground-reference cell: this scan's lowest ground
  std::vector<std::int32_t> coarse_ground_cell_;  // and the fine cell it lies in
  Eigen::Index level_stride_ = 1;                 // rows, of the walk that samples the re-levelling
  std::vector<float> near_lowest_;  // per ground-reference cell: lowest within edge_reach
  std::vector<float> scratch_;
  std::vector<float> differences_;
  std::vector<std::int32_t> below_;  // per range-image column: the last return seen
  std::vector<std::int32_t> cells_;  // per return of the newest scan: its cell, -1 outside

  std::vector<float> zmax_;
  std::vector<float> zmin_;
  std::vector<float> height_;
  std::vector<std::uint8_t> binary_;
  std::vector<std::uint8_t> count_;        // per cell: the newest scan's returns (saturating)
  std::vector<std::int32_t> memory_at_;    // per cell: index into memory_, -1 if none
  std::vector<std::int32_t> touched_;      // cells with data this scan
  std::vector<std::int32_t> first_cells_;  // workspace of the scatter: the newest scan's cells
  std::vector<std::int32_t> obstacles_;
  std::vector<std::int32_t> certain_;
  std::vector<std::int32_t> structure_;
  std::vector<std::int32_t> marked_;  // cells with a memory_at_ entry
  std::size_t newest_cells_ = 0;      // touched_[0, newest_cells_) are the newest scan's cells
  GroundMemory ground_;
  std::vector<Remembered> memory_;
  std::vector<RangeImage> images_;  // ring: the newest and the free_scans before it
  std::size_t newest_image_ = 0;
  std::size_t images_filled_ = 0;
  GroundReference reference_;
};

}  // namespace hexguide
