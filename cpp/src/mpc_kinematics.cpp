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

void trailer_headings(const double* states, std::size_t steps, double psi0, double hinge_offset,
                      double cane_length, double* headings) {
  if (steps == 0) {
    return;
  }
  headings[0] = psi0;
  double hx = states[0] - hinge_offset * std::cos(states[2]);
  double hy = states[1] - hinge_offset * std::sin(states[2]);
  for (std::size_t k = 1; k < steps; ++k) {
    const double* st = states + 3 * k;
    const double nx = st[0] - hinge_offset * std::cos(st[2]);
    const double ny = st[1] - hinge_offset * std::sin(st[2]);
    const double dx = nx - hx;
    const double dy = ny - hy;
    const double travel = std::hypot(dx, dy);
    double psi = headings[k - 1];
    if (travel > 0.0) {
      const double alpha = std::atan2(dy, dx);
      const double half = 0.5 * (psi - alpha);
      // half-angle form: smooth through the unstable equilibrium psi - alpha = pi (backing
      // straight into the user), where the tangent itself is infinite
      psi = alpha +
            2.0 * std::atan2(std::exp(-travel / cane_length) * std::sin(half), std::cos(half));
    }
    headings[k] = psi;
    hx = nx;
    hy = ny;
  }
}

}  // namespace hexguide
