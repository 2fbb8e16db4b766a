// FC-MPC kernels: the robot-user barrier values and gradients the QP assembly needs each cycle.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "arrays.hpp"
#include "hexguide/mpc_cbf.hpp"
#include "registry.hpp"

namespace hexguide::bindings {
namespace {

py::tuple mpc_cbf(const py::object& states_obj, const py::object& ellipses_obj, double d_safe,
                  bool user, double s, double cane_angle) {
  auto states = as_double_array(states_obj, "states");
  auto ellipses = as_double_array(ellipses_obj, "ellipses");
  require_shape(states, "states", {-1, 3});
  require_shape(ellipses, "ellipses", {-1, states.shape(0), 5});
  const auto steps = static_cast<std::size_t>(states.shape(0));
  const auto count = static_cast<std::size_t>(ellipses.shape(0));
  py::array_t<double> h({ellipses.shape(0), states.shape(0)});
  py::array_t<double> grad({ellipses.shape(0), states.shape(0), static_cast<py::ssize_t>(3)});
  CbfPoint point;
  point.user = user;
  point.s = s;
  point.cane_angle = cane_angle;
  // A few microseconds of work: releasing the GIL would cost more than it saves.
  ellipse_cbf(states.data(), steps, ellipses.data(), count, d_safe, point, h.mutable_data(),
              grad.mutable_data());
  return py::make_tuple(h, grad);
}

void bind_mpc(py::module_& module) {
  module.def("mpc_cbf", &mpc_cbf, py::arg("states"), py::arg("ellipses"), py::arg("d_safe"),
             py::arg("user"), py::arg("s"), py::arg("cane_angle"),
             R"doc(Robot or user barrier h (eq. 19) and its gradient w.r.t. the robot state.

Parameters
----------
states : (T, 3) robot states (x, y, theta).
ellipses : (m, T, 5) ellipses (cx, cy, a, b, theta) per step, a, b > 0.
d_safe : safety distance.
user : evaluate at the user's grasp instead of the robot's centre.
s : cane length (user only).
cane_angle : cane joint angle phi (user only).

Returns
-------
h : (m, T); grad : (m, T, 3).)doc");
}

}  // namespace
}  // namespace hexguide::bindings

HEXGUIDE_REGISTER_BINDINGS(mpc, hexguide::bindings::bind_mpc);
