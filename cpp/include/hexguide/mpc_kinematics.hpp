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

}  // namespace hexguide
