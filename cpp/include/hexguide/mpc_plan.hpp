// The exact FC-MPC problem evaluated on a plan (paper eqs. 12, 20, 22): the exact rollout, the
// barrier values and discrete barrier conditions of every obstacle over the whole horizon, how far
// each agent's worst condition falls short at each step, and the tracking cost. The SQP's step
// check evaluates every candidate plan with it, several times per cycle.
#pragma once

#include <cstddef>

#include "hexguide/mpc_cbf.hpp"

namespace hexguide {

// The quadratic weights of eq. 22, each a row-major symmetric 3x3 matrix.
struct PlanWeights {
  const double* q = nullptr;           // stage route tracking, k = 1..Z-1
  const double* q_terminal = nullptr;  // terminal route tracking, k = Z
  const double* r = nullptr;           // force compliance u_k - mu^k v_tgt
  const double* s = nullptr;           // smoothness u_k - u_{k-1}
};

// The barriers of eq. 20: `agents` = 0 (none), 1 (robot) or 2 (robot and user).
// The user is placed by one of two models (docs/mpc.md, "Where the user is"):
//   rigid   : on a cane of length `s` pivoting at the robot's centre, at the measured cane angle
//             held over the horizon (eq. 18 with phi);
//   trailer : `cane_length` behind a hinge `hinge_offset` behind the robot's centre, pulled along
//             the cane (`trailer_headings`), starting from the measured cane angle.
// With the trailer and the user's barrier on, the cane angle wrap(psi_k - theta_k) must also stay
// within `cane_bound` at k = 1..Z; its shortfall joins the user's.
struct PlanBarriers {
  std::size_t agents = 0;
  double d_safe_robot = 0.0;
  double d_safe_user = 0.0;
  double s = 0.0;           // rigid: cane length to the user's grasp
  double cane_angle = 0.0;  // measured at the start
  double beta = 1.0;        // decay rate
  bool trailer = false;
  double hinge_offset = 0.0;
  double cane_length = 0.0;
  double cane_bound = 0.0;                       // |cane angle| limit (rad), trailer only
  BarrierKind barrier = BarrierKind::kDistance;  // the clearance h measures (mpc_cbf.hpp)
};

// Input limits of eq. 15 and, optionally, the acceleration limits relative to the previous input.
struct PlanLimits {
  const double* bounds = nullptr;  // 3 entries, |u_k| <= bounds
  const double* step = nullptr;    // 3 entries, |u_k - u_{k-1}| <= step (may be inf), or null
};

// Clips `inputs` (z x 3) in place to the bounds and then, step by step from `u_prev` (within the
// bounds), to the acceleration limits: what the robot can execute.
void limit_inputs(double* inputs, std::size_t z, const double* u_prev, const PlanLimits& limits);

// Evaluates `inputs` (z x 3) from `state` on the exact problem.
//   ellipses   : count x (z+1) x 5 obstacles, row-major
//   mu_pow     : z entries mu^k
//   v_tgt      : 3; reference : (z+1) x 3 (row 0 unused); u_prev : 3
// Outputs (row-major, written in full):
//   states     : (z+1) x 3 exact rollout (eq. 12)
//   h          : agents x count x (z+1) barrier values
//   conditions : agents x count x z, h(x_{k+1}) - (1 - beta) h(x_k)
//   shortfall  : 2 x z, max(0, -min over obstacles of the condition) per agent and step (the
//                smallest slack meeting the exact conditions), the user's also covering the cane
//                angle bound; rows of absent agents are zero
//   headings   : z+1 user headings psi_k (user to hinge, or to the centre for the rigid cane)
// Returns the eq. 22 cost without the slack term, heading errors wrapped to (-pi, pi].
double evaluate_plan(const double* state, const double* inputs, std::size_t z, double dt,
                     const double* ellipses, std::size_t count, const PlanBarriers& barriers,
                     const PlanWeights& weights, const double* mu_pow, const double* v_tgt,
                     const double* reference, const double* u_prev, double* states, double* h,
                     double* conditions, double* shortfall, double* headings);

// The user point of `barriers`' model for user headings psi_k along the states.
CbfPoint user_point(const PlanBarriers& barriers, const double* headings);

}  // namespace hexguide
