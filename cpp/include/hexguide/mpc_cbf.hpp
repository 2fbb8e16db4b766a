// Robot-user control barrier functions against elliptical obstacles (paper eqs. 18-19), the hot
// kernel of the FC-MPC's per-cycle assembly.
#pragma once

#include <cstddef>

namespace hexguide {

// Which clearance the barrier measures.
//   kDistance: the signed Euclidean distance from the point to the ellipse (negative inside),
//              so h(p) = dist(p, E) - d_safe; it never over-estimates the clearance.
//   kPaper:    eq. 19, ||p - c|| - d(p) with d(p) the centre-to-boundary distance along the
//              ray to p; exact for circles and on the axes, but off the axes of an elongated
//              ellipse it exceeds the true clearance. Kept for the ablation.
enum class BarrierKind : int { kDistance = 0, kPaper = 1 };

// Where the barrier is evaluated: the robot's centre, or its user at
//   (x, y) - s (cos(theta + cane_angle), sin(theta + cane_angle)) - length (cos psi_k, sin psi_k).
// The rigid cane of eq. 18 is s = cane length, cane_angle = phi, length = 0: the user swings with
// the heading. The trailer is s = hinge offset, cane_angle = 0, length = hinge-to-user length and
// psi_k the user's heading (user to hinge) at step k, held: the user point then moves with the
// heading only through the hinge, unless the headings are variables of the QP themselves
// (`heading_variable`: the trailer's headings linearised with the robot's states, the rows then
// carry a fourth coefficient, on psi_k).
struct CbfPoint {
  bool user = false;
  double s = 0.0;
  double cane_angle = 0.0;
  double length = 0.0;
  const double* headings = nullptr;  // psi_k per step, read when length != 0
  BarrierKind barrier = BarrierKind::kDistance;
  bool heading_variable = false;  // read when length != 0
};

// Coefficients per state of one agent's barrier rows: (x, y) for the robot, (x, y, theta) for the
// user, (x, y, theta, psi) for a user whose headings are QP variables.
std::size_t cbf_row_width(const CbfPoint& point);

// h = clearance(p, E) - d_safe (see BarrierKind) and dh/d(x, y, theta) of the robot state, for
// every ellipse at every step.
//   states   : steps x 3 robot states (x, y, theta), row-major
//   ellipses : count x steps x 5 (cx, cy, a, b, theta), row-major, a, b > 0
//   h        : count x steps (output)
//   grad     : count x steps x 3 (output)
// For eq. 19 a point exactly at a centre is evaluated along the major axis, where h and its
// gradient have finite limits; the distance barrier is defined everywhere (at the centre of a
// non-circular ellipse the gradient takes one of the two minor-axis directions).
void ellipse_cbf(const double* states, std::size_t steps, const double* ellipses, std::size_t count,
                 double d_safe, const CbfPoint& point, double* h, double* grad);

// The linearised discrete-time barrier rows of eq. 20 for one agent about the nominal states
// x̄_0..x̄_Z, rearranged so that only the variables x_1..x_Z stay on the left:
//   G_{k+1} x_{k+1} - (1 - beta) G_k x_k  >=  lower_k,   k = 0..Z-1 (x_0 is data, G_k = dh/dx at
//   x̄_k) lower_k = -h_{k+1} + G_{k+1} x̄_{k+1} + (1 - beta)(h_k - G_k x̄_k) + margin   (G_0 x_0 kept
//   in h_0)
// (the slack, when there is one, has the constant coefficient 1 and is not written here).
//   states   : (Z+1) x 3, ellipses : count x (Z+1) x 5
//   next     : slots x Z x width coefficients of x_{k+1}, width = cbf_row_width(point): 2 (x, y)
//              for the robot, 3 for the user, whose position moves with the heading, 4 when the
//              user's heading psi_{k+1} is a variable too (its nominal is point.headings)
//   prev     : slots x (Z-1) x width coefficients of x_k, k >= 1
//   lower    : slots x Z
// Slots count..slots-1 (no obstacle this cycle) get zero coefficients and lower = -infinity.
void cbf_rows(const double* states, std::size_t horizon, const double* ellipses, std::size_t count,
              std::size_t slots, double d_safe, const CbfPoint& point, double beta, double margin,
              double infinity, double* next, double* prev, double* lower);

}  // namespace hexguide
