// The omnidirectional kinematics of the FC-MPC (paper eq. 12), rolled out over a horizon.
#pragma once

#include <cstddef>

namespace hexguide {

// States x_0..x_Z of x_{k+1} = x_k + dt R(theta_k) u_k from `state` (x, y, theta) under body-frame
// inputs u_k = (vx, vy, wz).
//   inputs : steps x 3, row-major
//   out    : (steps + 1) x 3, row-major (output)
// The sums are accumulated as offsets from the start and added to it last, as numpy's cumulative
// sums do, so that both versions give the same numbers.
void rollout(const double* state, const double* inputs, std::size_t steps, double dt, double* out);

// The user's heading psi_k (the direction from the user to the cane's hinge) along robot states
// x_0..x_{steps-1}, for a user pulled along the cane like a trailer. The hinge sits `hinge_offset`
// behind the robot's centre, the user `cane_length` behind the hinge; psi_0 is given. Between two
// states the hinge is taken to move on the straight segment joining its positions, over which the
// trailer equation d psi / d sigma = -sin(psi - alpha) / L (sigma the hinge's path length, alpha
// its direction of travel) has the exact solution tan((psi - alpha) / 2) ~ exp(-sigma / L).
//   states   : steps x 3, row-major
//   headings : steps (output), continuous (not wrapped)
void trailer_headings(const double* states, std::size_t steps, double psi0, double hinge_offset,
                      double cane_length, double* headings);

}  // namespace hexguide
