// The ground the robot has walked past: the lowest ground return of each coarse world cell, for
// the last `max_age` scans, in a square window that scrolls with the robot.
//
// A ring that hits a curb's face saw the ground right in front of it a moment earlier, and a ring
// that now passes over a platform edge saw the ground up to that edge: remembering the ground for
// a second or two puts the street next to every step into the same frame as the step itself.
// Heights are measured from the ground below the robot, which rises and falls as it walks a
// slope, so the memory is re-levelled against each new scan (`shift`).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <vector>

namespace hexguide {

class GroundMemory {
 public:
  // A window of n x n coarse cells remembering each for `max_age` scans; forgets everything.
  void configure(Eigen::Index n, int max_age);
  void clear();

  // Moves the window so that its first cell is the world coarse cell (x0, y0) at scan `scan`;
  // cells that leave the window are forgotten.
  void place(std::int64_t x0, std::int64_t y0, std::int64_t scan);

  // The remembered ground of window cell (ix, iy), +inf if none is recent enough.
  float at(Eigen::Index ix, Eigen::Index iy) const {
    const Cell& c = cells_[static_cast<std::size_t>(iy * n_ + ix)];
    return scan_ - c.seen <= max_age_ ? c.z + bias_ : std::numeric_limits<float>::infinity();
  }

  // This scan's ground at window cell (ix, iy): its lowest return z, which lies in the fine world
  // cell (fine_x, fine_y) of the local map's lattice.
  void observe(Eigen::Index ix, Eigen::Index iy, float z, std::int32_t fine_x,
               std::int32_t fine_y) {
    Cell& c = cells_[static_cast<std::size_t>(iy * n_ + ix)];
    c.z = z - bias_;
    c.seen = scan_;
    c.fine_x = fine_x;
    c.fine_y = fine_y;
  }
  // The fine world cell the remembered ground of window cell (ix, iy) was seen in (meaningful
  // only where at() is finite).
  std::int32_t fine_x(Eigen::Index ix, Eigen::Index iy) const {
    return cells_[static_cast<std::size_t>(iy * n_ + ix)].fine_x;
  }
  std::int32_t fine_y(Eigen::Index ix, Eigen::Index iy) const {
    return cells_[static_cast<std::size_t>(iy * n_ + ix)].fine_y;
  }

  // Adds dz to every remembered height.
  void shift(float dz) { bias_ += dz; }

  Eigen::Index size() const { return n_; }

 private:
  struct Cell {
    float z = 0.0f;
    std::int32_t seen = std::numeric_limits<std::int32_t>::min() / 2;  // never
    std::int32_t fine_x = 0;
    std::int32_t fine_y = 0;
  };
  Eigen::Index n_ = 0;
  int max_age_ = 0;
  std::int64_t x0_ = 0;
  std::int64_t y0_ = 0;
  // Scan numbers wrap after 2^31 scans (7 years at 10 Hz); ages are differences.
  std::int32_t scan_ = 0;
  float bias_ = 0.0f;
  bool placed_ = false;
  std::vector<Cell> cells_;
  std::vector<Cell> spare_;
};

}  // namespace hexguide
