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

// The trailer equation of `trailer_headings` linearised about nominal states and headings, as
// the QP's equality rows with the headings psi_1..psi_Z as variables:
//   psi_{k+1} + next_k . x_{k+1} + prev_k . (x_k, psi_k) = rhs_k,   k = 0..Z-1,
// next_k = -d psi_{k+1} / d x_{k+1}, prev_k = -d psi_{k+1} / d (x_k, psi_k); x_0 and psi_0 are
// data, so the row of k = 0 has no prev and keeps them in rhs_0. The derivatives are exact for
// the closed-form step (half-angle form), written so that they stay accurate as the hinge's
// travel goes to zero, where they tend to those of d psi = -(e_psi x d hinge) / L.
//   states   : (Z+1) x 3, headings : Z+1 (psi_k along the states, e.g. from trailer_headings)
//   next     : Z x 3, prev : (Z-1) x 4, rhs : Z (outputs)
void trailer_rows(const double* states, const double* headings, std::size_t horizon,
                  double hinge_offset, double cane_length, double* next, double* prev, double* rhs);

}  // namespace hexguide
