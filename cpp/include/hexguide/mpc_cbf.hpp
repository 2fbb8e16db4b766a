// Robot-user control barrier functions against elliptical obstacles (paper eqs. 18-19), the hot
// kernel of the FC-MPC's per-cycle assembly.
#pragma once

#include <cstddef>

namespace hexguide {

// Where the barrier is evaluated: the robot's centre, or the user's grasp `s` behind it along
// heading + cane angle (eq. 18 with the measured cane joint angle).
struct CbfPoint {
  bool user = false;
  double s = 0.0;
  double cane_angle = 0.0;
};

// h = ||p - c|| - d(p) - d_safe with d(p) the centre-to-boundary distance along the ray to p, and
// dh/d(x, y, theta) of the robot state, for every ellipse at every step.
//   states   : steps x 3 robot states (x, y, theta), row-major
//   ellipses : count x steps x 5 (cx, cy, a, b, theta), row-major, a, b > 0
//   h        : count x steps (output)
//   grad     : count x steps x 3 (output)
// A point exactly at a centre is evaluated along the major axis, where h and its gradient have
// finite limits.
void ellipse_cbf(const double* states, std::size_t steps, const double* ellipses, std::size_t count,
                 double d_safe, const CbfPoint& point, double* h, double* grad);

}  // namespace hexguide
