#include "hexguide/mpc_kinematics.hpp"

#include <cmath>

namespace hexguide {

void rollout(const double* state, const double* inputs, std::size_t steps, double dt, double* out) {
  out[0] = state[0];
  out[1] = state[1];
  out[2] = state[2];
  double dx = 0.0;
  double dy = 0.0;
  double dtheta = 0.0;
  for (std::size_t k = 0; k < steps; ++k) {
    const double* u = inputs + 3 * k;
    const double theta = k == 0 ? state[2] : dtheta + state[2];
    const double c = std::cos(theta);
    const double s = std::sin(theta);
    dx += dt * (c * u[0] - s * u[1]);
    dy += dt * (s * u[0] + c * u[1]);
    dtheta += u[2] * dt;
    double* next = out + 3 * (k + 1);
    next[0] = dx + state[0];
    next[1] = dy + state[1];
    next[2] = dtheta + state[2];
  }
}

}  // namespace hexguide
