// The ground below every cell of the local map, from the returns alone, on any terrain.
//
// The reference height of a point p is the lowest height reachable from a return by going down
// no steeper than the ground may slope:
//   ref(p) = min over returns j of (z_j + max_slope * |p - p_j|),
// the lower envelope of cones of that slope standing on the returns. On ground that slopes less
// than max_slope (ramps, rough ground) every return lies on or above the envelope, so heights
// above it measure steps, not slopes: a curb's top stands out by its height over the street
// next to it, a drop-off's lip by its height over the lower ground beyond, and a wall without
// any ground in view by its own vertical extent. Computed on a coarse grid (about 15 cm) by two
// chamfer sweeps, O(cells), whatever the fine grid's resolution.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace hexguide {

class GroundReference {
 public:
  // A coarse grid of `nx` x `ny` cells of side `cell`; every cell starts with no return.
  void reset(Eigen::Index nx, Eigen::Index ny, double cell);

  // Lowers cell (ix, iy) to z if z is lower.
  void add(Eigen::Index ix, Eigen::Index iy, float z) {
    float& v = lowest_[static_cast<std::size_t>(iy * nx_ + ix)];
    v = z < v ? z : v;
  }

  // The envelope of cones of slope `max_slope` (8-neighbour chamfer distances, which exceed the
  // Euclidean by at most 8 %, so the envelope is never lower than the exact one).
  void solve(double max_slope);

  // The lowest return added to cell (ix, iy) so far (+inf if none).
  float lowest(Eigen::Index ix, Eigen::Index iy) const {
    return lowest_[static_cast<std::size_t>(iy * nx_ + ix)];
  }
  // Row-major nx x ny of the lowest returns (+inf where none).
  const float* lowest_data() const { return lowest_.data(); }
  float at(Eigen::Index ix, Eigen::Index iy) const {
    return reference_[static_cast<std::size_t>(iy * nx_ + ix)];
  }
  Eigen::Index nx() const { return nx_; }
  Eigen::Index ny() const { return ny_; }

 private:
  Eigen::Index nx_ = 0;
  Eigen::Index ny_ = 0;
  double cell_ = 0.1;
  std::vector<float> lowest_;
  std::vector<float> reference_;
};

}  // namespace hexguide
