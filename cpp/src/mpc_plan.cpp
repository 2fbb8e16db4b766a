#include "hexguide/mpc_plan.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "hexguide/mpc_cbf.hpp"
#include "hexguide/mpc_kinematics.hpp"

namespace hexguide {
namespace {

constexpr double kPi = 3.14159265358979323846;

// (a + pi) mod 2 pi - pi with a floor modulo, as numpy's `%` computes it.
double wrap(double angle) {
  const double period = 2.0 * kPi;
  double r = std::fmod(angle + kPi, period);
  if (r < 0.0) {
    r += period;
  }
  return r - kPi;
}

double quadratic(const double* w, const double* e) {
  double total = 0.0;
  for (int i = 0; i < 3; ++i) {
    double row = 0.0;
    for (int j = 0; j < 3; ++j) {
      row += w[3 * i + j] * e[j];
    }
    total += row * e[i];
  }
  return total;
}

}  // namespace

CbfPoint user_point(const PlanBarriers& barriers, const double* headings) {
  CbfPoint point;
  point.user = true;
  if (barriers.trailer) {
    point.s = barriers.hinge_offset;
    point.length = barriers.cane_length;
    point.headings = headings;
  } else {
    point.s = barriers.s;
    point.cane_angle = barriers.cane_angle;
  }
  return point;
}

void limit_inputs(double* inputs, std::size_t z, const double* u_prev, const PlanLimits& limits) {
  const double* before = u_prev;
  for (std::size_t k = 0; k < z; ++k) {
    double* u = inputs + 3 * k;
    for (int i = 0; i < 3; ++i) {
      u[i] = std::clamp(u[i], -limits.bounds[i], limits.bounds[i]);
      if (limits.step != nullptr) {
        // between u[i] and the previous input, both within the bounds
        u[i] = std::clamp(u[i], before[i] - limits.step[i], before[i] + limits.step[i]);
      }
    }
    before = u;
  }
}

double evaluate_plan(const double* state, const double* inputs, std::size_t z, double dt,
                     const double* ellipses, std::size_t count, const PlanBarriers& barriers,
                     const PlanWeights& weights, const double* mu_pow, const double* v_tgt,
                     const double* reference, const double* u_prev, double* states, double* h,
                     double* conditions, double* shortfall, double* headings) {
  const std::size_t steps = z + 1;
  rollout(state, inputs, z, dt, states);
  if (barriers.trailer) {
    trailer_headings(states, steps, state[2] + barriers.cane_angle, barriers.hinge_offset,
                     barriers.cane_length, headings);
  } else {
    for (std::size_t k = 0; k < steps; ++k) {
      headings[k] = states[3 * k + 2] + barriers.cane_angle;
    }
  }

  std::fill(shortfall, shortfall + 2 * z, 0.0);
  const double keep = 1.0 - barriers.beta;
  for (std::size_t agent = 0; agent < barriers.agents && count > 0; ++agent) {
    CbfPoint point = agent == 1 ? user_point(barriers, headings) : CbfPoint{};
    point.barrier = barriers.barrier;
    const double d_safe = point.user ? barriers.d_safe_user : barriers.d_safe_robot;
    double* ha = h + agent * count * steps;
    // the barrier kernel writes gradients too; this evaluation has no use for them
    static thread_local std::vector<double> grad;
    grad.resize(count * steps * 3);
    ellipse_cbf(states, steps, ellipses, count, d_safe, point, ha, grad.data());
    double* ca = conditions + agent * count * z;
    double* sa = shortfall + agent * z;
    for (std::size_t j = 0; j < count; ++j) {
      const double* hj = ha + j * steps;
      double* cj = ca + j * z;
      for (std::size_t k = 0; k < z; ++k) {
        cj[k] = hj[k + 1] - keep * hj[k];
        sa[k] = std::max(sa[k], -cj[k]);
      }
    }
  }
  if (barriers.trailer && barriers.agents == 2) {
    // a plain state constraint, not a decaying barrier: the cane must never fold past the bound
    for (std::size_t k = 0; k < z; ++k) {
      const double angle = wrap(headings[k + 1] - states[3 * (k + 1) + 2]);
      shortfall[z + k] = std::max(shortfall[z + k], std::abs(angle) - barriers.cane_bound);
    }
  }

  double cost = 0.0;
  for (std::size_t k = 1; k <= z; ++k) {
    double err[3];
    for (int i = 0; i < 3; ++i) {
      err[i] = states[3 * k + i] - reference[3 * k + i];
    }
    err[2] = wrap(err[2]);
    cost += quadratic(k == z ? weights.q_terminal : weights.q, err);
  }
  for (std::size_t k = 0; k < z; ++k) {
    const double* u = inputs + 3 * k;
    const double* before = k == 0 ? u_prev : inputs + 3 * (k - 1);
    double fc[3];
    double du[3];
    for (int i = 0; i < 3; ++i) {
      fc[i] = u[i] - mu_pow[k] * v_tgt[i];
      du[i] = u[i] - before[i];
    }
    cost += quadratic(weights.r, fc) + quadratic(weights.s, du);
  }
  return cost;
}

}  // namespace hexguide
