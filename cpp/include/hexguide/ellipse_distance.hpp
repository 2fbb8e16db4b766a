// Signed Euclidean distance from a point to an ellipse, with the outward normal at the nearest
// boundary point: the clearance the robot-user barriers need and a test of whether an ellipse
// reaches into a disc (the robot's own footprint).
#pragma once

namespace hexguide {

struct EllipseDistance {
  // > 0 outside, < 0 inside, 0 on the boundary (m).
  double distance = 0.0;
  // Unit outward normal of the boundary at the nearest point (world frame): the gradient of the
  // signed distance with respect to the point wherever that gradient exists.
  double normal_x = 1.0;
  double normal_y = 0.0;
};

// The ellipse (cx, cy, a, b, theta) in any labelling (a < b is allowed), a, b > 0 and finite.
//
// The distance is found by Newton's method on the Lagrange condition
// F(t) = (a u / (t + a^2))^2 + (b v / (t + b^2))^2 - 1 = 0 (u, v the point's |coordinates| in the
// ellipse frame, a >= b), solved for s = t + b^2 so that a point near the major axis keeps its
// tiny offset from the pole, started from a lower bound of its root. F is convex and decreasing
// there, so the iterates increase monotonically towards the root and never pass it, and the
// distance to the boundary point of every iterate is at most the true distance: an unconverged
// result can only under-estimate the clearance.
EllipseDistance ellipse_distance(double px, double py, double cx, double cy, double a, double b,
                                 double theta);

}  // namespace hexguide
