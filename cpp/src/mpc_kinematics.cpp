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

void trailer_rows(const double* states, const double* headings, std::size_t horizon,
                  double hinge_offset, double cane_length, double* next, double* prev,
                  double* rhs) {
  for (std::size_t k = 0; k < horizon; ++k) {
    const double* a = states + 3 * k;
    const double* b = states + 3 * (k + 1);
    const double ca = std::cos(a[2]);
    const double sa = std::sin(a[2]);
    const double cb = std::cos(b[2]);
    const double sb = std::sin(b[2]);
    const double dx = (b[0] - hinge_offset * cb) - (a[0] - hinge_offset * ca);
    const double dy = (b[1] - hinge_offset * sb) - (a[1] - hinge_offset * sa);
    const double travel = std::hypot(dx, dy);
    const double psi = headings[k];
    // travel direction (any, for no travel: the derivatives' limit does not depend on it)
    const double ux = travel > 0.0 ? dx / travel : 1.0;
    const double uy = travel > 0.0 ? dy / travel : 0.0;
    const double alpha = std::atan2(uy, ux);
    const double half = 0.5 * (psi - alpha);
    const double ch = std::cos(half);
    const double sh = std::sin(half);
    // 1 - exp(-travel / L) and its ratio to the travel, both without cancellation
    const double lost = -std::expm1(-travel / cane_length);
    const double lost_rate = travel > 0.0 ? lost / travel : 1.0 / cane_length;
    const double kept = 1.0 - lost;
    const double denom = ch * ch + kept * kept * sh * sh;
    const double rel_sin = 2.0 * sh * ch;      // sin(psi - alpha)
    const double rel_cos = ch * ch - sh * sh;  // cos(psi - alpha)
    const double d_psi = kept / denom;         // d psi_{k+1} / d psi_k
    // d psi_{k+1} / d alpha = 1 - kept / denom, so its share through the direction of travel is
    // (1 - kept / denom) / travel along the normal; (denom - kept) = lost (cos + lost sin^2(half))
    const double normal = lost_rate * (rel_cos + lost * sh * sh) / denom;
    const double along = -kept * rel_sin / (cane_length * denom);
    // d psi_{k+1} / d (hinge_{k+1} - hinge_k)
    const double gx = -normal * uy + along * ux;
    const double gy = normal * ux + along * uy;
    double* nk = next + 3 * k;
    nk[0] = -gx;
    nk[1] = -gy;
    // d hinge / d theta = hinge_offset (sin, -cos) of theta
    nk[2] = -hinge_offset * (gx * sb - gy * cb);
    double value = headings[k + 1] + nk[0] * b[0] + nk[1] * b[1] + nk[2] * b[2];
    if (k > 0) {
      double* pk = prev + 4 * (k - 1);
      pk[0] = gx;
      pk[1] = gy;
      pk[2] = hinge_offset * (gx * sa - gy * ca);
      pk[3] = -d_psi;
      value += pk[0] * a[0] + pk[1] * a[1] + pk[2] * a[2] + pk[3] * psi;
    }
    rhs[k] = value;
  }
}

}  // namespace hexguide
