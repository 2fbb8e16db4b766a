// FC-MPC kernels: the robot-user barrier values and gradients the QP assembly needs each cycle.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "arrays.hpp"
#include "hexguide/mpc_cbf.hpp"
#include "hexguide/mpc_kinematics.hpp"
#include "hexguide/mpc_plan.hpp"
#include "registry.hpp"

namespace hexguide::bindings {
namespace {

BarrierKind barrier_kind(const std::string& name) {
  if (name == "distance") {
    return BarrierKind::kDistance;
  }
  if (name == "paper") {
    return BarrierKind::kPaper;
  }
  throw py::value_error("barrier must be 'distance' or 'paper', got '" + name + "'");
}

// The user point of a barrier call; `headings` (one per state) is required when `length` != 0
// and kept alive by `held` for the duration of the call.
CbfPoint barrier_point(bool user, double s, double cane_angle, double length,
                       const py::object& headings_obj, py::ssize_t steps,
                       py::array_t<double, py::array::c_style>& held) {
  CbfPoint point;
  point.user = user;
  point.s = s;
  point.cane_angle = cane_angle;
  if (user && length != 0.0) {
    if (headings_obj.is_none()) {
      throw py::value_error("headings must be given when length is not 0");
    }
    held = as_double_array(headings_obj, "headings");
    require_shape(held, "headings", {steps});
    point.length = length;
    point.headings = held.data();
  }
  return point;
}

py::tuple mpc_cbf(const py::object& states_obj, const py::object& ellipses_obj, double d_safe,
                  bool user, double s, double cane_angle, double length,
                  const py::object& headings_obj, const std::string& barrier) {
  auto states = as_double_array(states_obj, "states");
  auto ellipses = as_double_array(ellipses_obj, "ellipses");
  require_shape(states, "states", {-1, 3});
  require_shape(ellipses, "ellipses", {-1, states.shape(0), 5});
  const auto steps = static_cast<std::size_t>(states.shape(0));
  const auto count = static_cast<std::size_t>(ellipses.shape(0));
  py::array_t<double> h({ellipses.shape(0), states.shape(0)});
  py::array_t<double> grad({ellipses.shape(0), states.shape(0), static_cast<py::ssize_t>(3)});
  py::array_t<double, py::array::c_style> held;
  CbfPoint point = barrier_point(user, s, cane_angle, length, headings_obj, states.shape(0), held);
  point.barrier = barrier_kind(barrier);
  // A few microseconds of work: releasing the GIL would cost more than it saves.
  ellipse_cbf(states.data(), steps, ellipses.data(), count, d_safe, point, h.mutable_data(),
              grad.mutable_data());
  return py::make_tuple(h, grad);
}

// A writable C-contiguous float64 array of `size` entries, written in place (no copy is made).
double* output(py::array_t<double>& arr, const char* name, std::size_t size) {
  if (!arr.writeable() || !(arr.flags() & py::array::c_style) ||
      static_cast<std::size_t>(arr.size()) != size) {
    throw py::value_error(std::string(name) + " must be a writable contiguous float64 array of " +
                          std::to_string(size) + " entries");
  }
  return arr.mutable_data();
}

void mpc_cbf_rows(const py::object& states_obj, const py::object& ellipses_obj, double d_safe,
                  bool user, double s, double cane_angle, double beta, double margin,
                  double infinity, std::size_t slots, py::array_t<double> next,
                  py::array_t<double> prev, py::array_t<double> lower, double length,
                  const py::object& headings_obj, const std::string& barrier,
                  bool heading_variable) {
  auto states = as_double_array(states_obj, "states");
  auto ellipses = as_double_array(ellipses_obj, "ellipses");
  require_shape(states, "states", {-1, 3});
  require_shape(ellipses, "ellipses", {-1, states.shape(0), 5});
  if (states.shape(0) < 1) {
    throw py::value_error("states must have at least one row");
  }
  const auto z = static_cast<std::size_t>(states.shape(0) - 1);
  const auto count = static_cast<std::size_t>(ellipses.shape(0));
  if (count > slots) {
    throw py::value_error("ellipses has more obstacles than slots");
  }
  py::array_t<double, py::array::c_style> held;
  CbfPoint point = barrier_point(user, s, cane_angle, length, headings_obj, states.shape(0), held);
  point.barrier = barrier_kind(barrier);
  point.heading_variable = heading_variable;
  if (heading_variable && !(user && length != 0.0)) {
    throw py::value_error("heading_variable needs the user with length != 0 and headings");
  }
  const std::size_t width = cbf_row_width(point);
  double* next_out = output(next, "next", slots * z * width);
  double* prev_out = output(prev, "prev", slots * (z > 0 ? z - 1 : 0) * width);
  double* lower_out = output(lower, "lower", slots * z);
  cbf_rows(states.data(), z, ellipses.data(), count, slots, d_safe, point, beta, margin, infinity,
           next_out, prev_out, lower_out);
}

py::array_t<double> mpc_rollout(const py::object& state_obj, const py::object& inputs_obj,
                                double dt) {
  auto state = as_double_array(state_obj, "state");
  auto inputs = as_double_array(inputs_obj, "inputs");
  require_shape(state, "state", {3});
  require_shape(inputs, "inputs", {-1, 3});
  if (!(std::isfinite(dt) && dt > 0.0)) {
    throw py::value_error("dt must be finite and > 0, got " + std::to_string(dt));
  }
  py::array_t<double> out({inputs.shape(0) + 1, static_cast<py::ssize_t>(3)});
  rollout(state.data(), inputs.data(), static_cast<std::size_t>(inputs.shape(0)), dt,
          out.mutable_data());
  return out;
}

py::array_t<double> mpc_user_headings(const py::object& states_obj, double psi0,
                                      double hinge_offset, double cane_length) {
  auto states = as_double_array(states_obj, "states");
  require_shape(states, "states", {-1, 3});
  if (!(cane_length > 0.0)) {
    throw py::value_error("cane_length must be > 0");
  }
  py::array_t<double> out(states.shape(0));
  trailer_headings(states.data(), static_cast<std::size_t>(states.shape(0)), psi0, hinge_offset,
                   cane_length, out.mutable_data());
  return out;
}

void mpc_trailer_rows(const py::object& states_obj, const py::object& headings_obj,
                      double hinge_offset, double cane_length, py::array_t<double> next,
                      py::array_t<double> prev, py::array_t<double> rhs) {
  auto states = as_double_array(states_obj, "states");
  require_shape(states, "states", {-1, 3});
  if (states.shape(0) < 1) {
    throw py::value_error("states must have at least one row");
  }
  auto headings = as_double_array(headings_obj, "headings");
  require_shape(headings, "headings", {states.shape(0)});
  if (!(cane_length > 0.0) || !std::isfinite(cane_length)) {
    throw py::value_error("cane_length must be finite and > 0");
  }
  if (!std::isfinite(hinge_offset)) {
    throw py::value_error("hinge_offset must be finite");
  }
  const auto z = static_cast<std::size_t>(states.shape(0) - 1);
  double* next_out = output(next, "next", 3 * z);
  double* prev_out = output(prev, "prev", 4 * (z > 0 ? z - 1 : 0));
  double* rhs_out = output(rhs, "rhs", z);
  trailer_rows(states.data(), headings.data(), z, hinge_offset, cane_length, next_out, prev_out,
               rhs_out);
}

py::tuple mpc_evaluate(const py::object& state_obj, const py::object& inputs_obj, double dt,
                       const py::object& ellipses_obj, std::size_t agents, double d_safe_robot,
                       double d_safe_user, double s, double cane_angle, double beta,
                       const py::object& weights_obj, const py::object& mu_pow_obj,
                       const py::object& v_tgt_obj, const py::object& reference_obj,
                       const py::object& u_prev_obj, const py::object& bounds_obj,
                       const py::object& step_obj, double kappa_robot, double kappa_user,
                       bool trailer, double hinge_offset, double cane_length, double cane_bound,
                       const std::string& barrier) {
  if (trailer && !(cane_length > 0.0)) {
    throw py::value_error("cane_length must be > 0 for the trailer");
  }
  auto state = as_double_array(state_obj, "state");
  require_shape(state, "state", {3});
  auto given = as_double_array(inputs_obj, "inputs");
  require_shape(given, "inputs", {-1, 3});
  const py::ssize_t z = given.shape(0);
  // a copy: the limits are applied to it and it is returned as the plan's inputs
  py::array_t<double> inputs({z, static_cast<py::ssize_t>(3)});
  std::copy(given.data(), given.data() + given.size(), inputs.mutable_data());
  auto ellipses = as_double_array(ellipses_obj, "ellipses");
  require_shape(ellipses, "ellipses", {-1, z + 1, 5});
  auto weights = as_double_array(weights_obj, "weights");
  require_shape(weights, "weights", {4, 3, 3});
  auto mu_pow = as_double_array(mu_pow_obj, "mu_pow");
  require_shape(mu_pow, "mu_pow", {z});
  auto v_tgt = as_double_array(v_tgt_obj, "v_tgt");
  require_shape(v_tgt, "v_tgt", {3});
  auto reference = as_double_array(reference_obj, "reference");
  require_shape(reference, "reference", {z + 1, 3});
  auto u_prev = as_double_array(u_prev_obj, "u_prev");
  require_shape(u_prev, "u_prev", {3});
  if (agents > 2) {
    throw py::value_error("agents must be 0, 1 or 2");
  }
  PlanLimits limits;
  py::array_t<double, py::array::c_style> bounds;
  py::array_t<double, py::array::c_style> step;
  if (!bounds_obj.is_none()) {
    bounds = as_double_array(bounds_obj, "bounds");
    require_shape(bounds, "bounds", {3});
    limits.bounds = bounds.data();
    if (!step_obj.is_none()) {
      step = as_double_array(step_obj, "step");
      require_shape(step, "step", {3});
      limits.step = step.data();
    }
    limit_inputs(inputs.mutable_data(), static_cast<std::size_t>(z), u_prev.data(), limits);
  }
  const py::ssize_t count = ellipses.shape(0);
  const auto n_agents = static_cast<py::ssize_t>(agents);
  py::array_t<double> states({z + 1, static_cast<py::ssize_t>(3)});
  py::array_t<double> h({n_agents, count, z + 1});
  py::array_t<double> conditions({n_agents, count, z});
  py::array_t<double> shortfall({static_cast<py::ssize_t>(2), z});
  py::array_t<double> headings(z + 1);
  PlanBarriers barriers;
  barriers.agents = agents;
  barriers.d_safe_robot = d_safe_robot;
  barriers.d_safe_user = d_safe_user;
  barriers.s = s;
  barriers.cane_angle = cane_angle;
  barriers.beta = beta;
  barriers.trailer = trailer;
  barriers.hinge_offset = hinge_offset;
  barriers.cane_length = cane_length;
  barriers.cane_bound = cane_bound;
  barriers.barrier = barrier_kind(barrier);
  PlanWeights w;
  w.q = weights.data();
  w.q_terminal = weights.data() + 9;
  w.r = weights.data() + 18;
  w.s = weights.data() + 27;
  const double tracking =
      evaluate_plan(state.data(), inputs.data(), static_cast<std::size_t>(z), dt, ellipses.data(),
                    static_cast<std::size_t>(count), barriers, w, mu_pow.data(), v_tgt.data(),
                    reference.data(), u_prev.data(), states.mutable_data(), h.mutable_data(),
                    conditions.mutable_data(), shortfall.mutable_data(), headings.mutable_data());
  // the shortfall's summaries: its largest entry, sum, sum of squares and the soft-mode slack
  // cost kappa_1 ||delta_1||^2 + kappa_2 ||delta_2||^2 with delta = shortfall
  const double* sf = shortfall.data();
  double worst = 0.0;
  double total = 0.0;
  double squares = 0.0;
  double slack_cost = 0.0;
  for (py::ssize_t agent = 0; agent < 2; ++agent) {
    const double kappa = agent == 0 ? kappa_robot : kappa_user;
    for (py::ssize_t k = 0; k < z; ++k) {
      const double v = sf[agent * z + k];
      worst = std::max(worst, v);
      total += v;
      squares += v * v;
      slack_cost += kappa * v * v;
    }
  }
  return py::make_tuple(inputs, states, h, conditions, shortfall, tracking,
                        py::make_tuple(worst, total, squares, slack_cost), headings);
}

void bind_mpc(py::module_& module) {
  module.def("mpc_evaluate", &mpc_evaluate, py::arg("state"), py::arg("inputs"), py::arg("dt"),
             py::arg("ellipses"), py::arg("agents"), py::arg("d_safe_robot"),
             py::arg("d_safe_user"), py::arg("s"), py::arg("cane_angle"), py::arg("beta"),
             py::arg("weights"), py::arg("mu_pow"), py::arg("v_tgt"), py::arg("reference"),
             py::arg("u_prev"), py::arg("bounds") = py::none(), py::arg("step") = py::none(),
             py::arg("kappa_robot") = 0.0, py::arg("kappa_user") = 0.0, py::arg("trailer") = false,
             py::arg("hinge_offset") = 0.0, py::arg("cane_length") = 0.0,
             py::arg("cane_bound") = 0.0, py::arg("barrier") = "distance",
             R"doc(A plan evaluated on the exact FC-MPC problem (eqs. 12, 20, 22).

Parameters
----------
state : (3,) start; inputs : (Z, 3); dt : step (s).
ellipses : (m, Z+1, 5) obstacles.
agents : 0, 1 (robot) or 2 (robot and user) barrier families.
d_safe_robot, d_safe_user, s, cane_angle, beta : the barriers' parameters.
weights : (4, 3, 3) Q, Q_terminal, R, S.
mu_pow : (Z,) mu^k; v_tgt : (3,); reference : (Z+1, 3); u_prev : (3,).
bounds : (3,) input bounds the inputs are clipped to first, or None (used as given).
step : (3,) acceleration limits per step (may be inf), applied after the bounds, or None.
kappa_robot, kappa_user : slack weights of the slack cost below.
trailer : place the user as a trailer (hinge_offset behind the centre, cane_length behind the
    hinge, pulled along the cane from the cane angle) instead of on the rigid cane s; with the
    user's barrier on, |wrap(psi_k - theta_k)| <= cane_bound joins the user's shortfall.
barrier : "distance" (default) or "paper" (eq. 19), as in mpc_cbf.

Returns
-------
inputs : (Z, 3) as evaluated (a copy, limited when bounds are given); states : (Z+1, 3); h : (agents, m, Z+1); conditions : (agents, m, Z) h_{k+1} - (1-beta) h_k;
shortfall : (2, Z) max(0, -min_j condition) per agent and step; tracking : eq. 22 without slack;
(largest shortfall, their sum, their sum of squares, kappa-weighted sum of squares);
headings : (Z+1,) the user's heading psi_k (user to hinge, or to the centre on the rigid cane).)doc");
  module.def("mpc_user_headings", &mpc_user_headings, py::arg("states"), py::arg("psi0"),
             py::arg("hinge_offset"), py::arg("cane_length"),
             R"doc(The trailer user's heading psi_k (user to hinge) along robot states.

Parameters
----------
states : (T, 3) robot states; psi0 : heading at states[0] (theta_0 + cane angle).
hinge_offset : robot centre to hinge (m); cane_length : hinge to user (m), > 0.

Returns
-------
(T,) headings, continuous (not wrapped).)doc");
  module.def("mpc_rollout", &mpc_rollout, py::arg("state"), py::arg("inputs"), py::arg("dt"),
             R"doc(States x_0..x_Z of eq. 12 under body-frame inputs.

Parameters
----------
state : (3,) start (x, y, theta).
inputs : (Z, 3) inputs (vx, vy, wz).
dt : step (s).

Returns
-------
(Z+1, 3) states.)doc");
  module.def("mpc_cbf_rows", &mpc_cbf_rows, py::arg("states"), py::arg("ellipses"),
             py::arg("d_safe"), py::arg("user"), py::arg("s"), py::arg("cane_angle"),
             py::arg("beta"), py::arg("margin"), py::arg("infinity"), py::arg("slots"),
             py::arg("next").noconvert(), py::arg("prev").noconvert(), py::arg("lower").noconvert(),
             py::arg("length") = 0.0, py::arg("headings") = py::none(),
             py::arg("barrier") = "distance", py::arg("heading_variable") = false,
             R"doc(The linearised barrier rows of eq. 20 for one agent, written in place.

Parameters
----------
states : (Z+1, 3) nominal robot states.
ellipses : (m, Z+1, 5) obstacles, m <= slots.
d_safe, user, s, cane_angle : as in mpc_cbf.
beta : CBF decay rate; margin : back-off added to every lower bound.
infinity : the lower bound of the unused slots (-infinity).
slots : obstacle slots of the QP (m_max).
next : (slots * Z * w,) coefficients of x_{k+1}, w = 3 for the user, 2 for the robot, 4 for the
    user with heading_variable (x, y, theta, psi) (output).
prev : (slots * (Z-1) * w,) coefficients of x_k, k >= 1 (output).
lower : (slots * Z,) lower bounds (output).
length, headings : as in mpc_cbf.
barrier : "distance" (default) or "paper" (eq. 19), as in mpc_cbf.
heading_variable : the user's headings psi_k are QP variables (the trailer linearised): the rows
    get a coefficient on psi as well, about the nominal `headings`.)doc");
  module.def("mpc_trailer_rows", &mpc_trailer_rows, py::arg("states"), py::arg("headings"),
             py::arg("hinge_offset"), py::arg("cane_length"), py::arg("next").noconvert(),
             py::arg("prev").noconvert(), py::arg("rhs").noconvert(),
             R"doc(The trailer equation linearised as equality rows, written in place.

Rows psi_{k+1} + next_k . x_{k+1} + prev_k . (x_k, psi_k) = rhs_k, k = 0..Z-1, about nominal
states and headings (x_0, psi_0 data: the first row has no prev).

Parameters
----------
states : (Z+1, 3) nominal robot states; headings : (Z+1,) nominal user headings along them.
hinge_offset : robot centre to hinge (m); cane_length : hinge to user (m), > 0.
next : (Z * 3,) (output); prev : ((Z-1) * 4,) (output); rhs : (Z,) (output).)doc");
  module.def("mpc_cbf", &mpc_cbf, py::arg("states"), py::arg("ellipses"), py::arg("d_safe"),
             py::arg("user"), py::arg("s"), py::arg("cane_angle"), py::arg("length") = 0.0,
             py::arg("headings") = py::none(), py::arg("barrier") = "distance",
             R"doc(Robot or user barrier h and its gradient w.r.t. the robot state.

Parameters
----------
states : (T, 3) robot states (x, y, theta).
ellipses : (m, T, 5) ellipses (cx, cy, a, b, theta) per step, a, b > 0.
d_safe : safety distance.
user : evaluate at the user's grasp instead of the robot's centre.
s : cane length (user only).
cane_angle : cane joint angle phi (user only).
length : with headings (T,) psi_k, the user sits a further `length` behind along
    -(cos psi_k, sin psi_k), held (the trailer: s = hinge offset, cane_angle = 0).
barrier : "distance" (default): h = signed distance to the ellipse - d_safe, never above the
    true clearance; "paper": eq. 19, ||p - c|| - d(p) - d_safe with d(p) along the ray.

Returns
-------
h : (m, T); grad : (m, T, 3).)doc");
}

}  // namespace
}  // namespace hexguide::bindings

HEXGUIDE_REGISTER_BINDINGS(mpc, hexguide::bindings::bind_mpc);
