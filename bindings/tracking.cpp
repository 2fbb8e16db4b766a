// Obstacle tracking: the 9-state IMM Kalman filter of one obstacle and the container of all
// tracks that hexguide.ObstacleTracker drives.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "arrays.hpp"
#include "hexguide/obstacle_filter.hpp"
#include "registry.hpp"

namespace hexguide::bindings {
namespace {

EllipseVector as_ellipse(const py::handle& obj, const char* name) {
  auto arr = as_double_array(obj, name);
  require_shape(arr, name, {kEllipseDim});
  EllipseVector e;
  for (int i = 0; i < kEllipseDim; ++i) {
    e(i) = arr.at(i);
  }
  return e;
}

// Row indices: an integer array, so a fractional or huge index is an error rather than
// truncated into another row (ObstacleTrackSet::apply checks the range).
std::vector<int> as_rows(const py::handle& obj, const char* name) {
  auto arr = py::array::ensure(obj);
  if (!arr || (arr.dtype().kind() != 'i' && arr.dtype().kind() != 'u')) {
    throw py::type_error(std::string(name) + " must be an array of integers");
  }
  require_shape(arr, name, {-1});
  const auto wide = py::array_t<std::int64_t, py::array::forcecast>::ensure(arr);
  std::vector<int> rows(static_cast<std::size_t>(wide.shape(0)));
  for (py::ssize_t i = 0; i < wide.shape(0); ++i) {
    const std::int64_t r = wide.at(i);
    rows[static_cast<std::size_t>(i)] =
        r < 0 || r > std::numeric_limits<int>::max() ? -1 : static_cast<int>(r);
  }
  return rows;
}

py::tuple predict_tracks(const ObstacleTrackSet& set, int steps, double dt, double inflate_sigmas,
                         bool include_tentative, double growth_sigmas) {
  if (steps < 0) {
    throw py::value_error("steps must be >= 0");
  }
  const std::vector<int> rows = set.reported(include_tentative);
  const auto m = static_cast<py::ssize_t>(rows.size());
  py::array_t<std::int64_t> ids(m);
  py::array_t<double> ellipses({m, static_cast<py::ssize_t>(steps + 1), py::ssize_t{kEllipseDim}});
  py::array_t<double> velocities({m, py::ssize_t{2}});
  py::array_t<std::int8_t> status(m);
  auto id = ids.mutable_unchecked<1>();
  auto vel = velocities.mutable_unchecked<2>();
  auto st = status.mutable_unchecked<1>();
  double* out = ellipses.mutable_data();
  {
    py::gil_scoped_release release;
    for (py::ssize_t i = 0; i < m; ++i) {
      const int r = rows[static_cast<std::size_t>(i)];
      const ObstacleFilter& filter = set.filter(r);
      filter.predict_horizon(steps, dt, inflate_sigmas, out + i * (steps + 1) * kEllipseDim,
                             growth_sigmas);
      const ObstacleState x = filter.state();
      id(i) = set.id(r);
      vel(i, 0) = x(2);
      vel(i, 1) = x(3);
      st(i) = static_cast<std::int8_t>(set.status(r));
    }
  }
  return py::make_tuple(ids, ellipses, velocities, status);
}

void bind_tracking(py::module_& m) {
  py::enum_<MotionModel>(m, "MotionModel")
      .value("STATIC", MotionModel::kStatic)
      .value("CONSTANT_VELOCITY", MotionModel::kConstantVelocity)
      .value("CONSTANT_ACCELERATION", MotionModel::kConstantAcceleration);

  // The defaults of these two structs are hexguide.TrackerConfig's (it reads them from here).
  py::class_<ObstacleFilterConfig>(m, "ObstacleFilterConfig",
                                   "Noise and model-switching parameters of the obstacle filter.")
      .def(py::init<>())
      .def_readwrite("sigma_position", &ObstacleFilterConfig::sigma_position)
      .def_readwrite("sigma_axis", &ObstacleFilterConfig::sigma_axis)
      .def_readwrite("sigma_theta", &ObstacleFilterConfig::sigma_theta)
      .def_readwrite("q_static", &ObstacleFilterConfig::q_static)
      .def_readwrite("q_velocity", &ObstacleFilterConfig::q_velocity)
      .def_readwrite("q_jerk", &ObstacleFilterConfig::q_jerk)
      .def_readwrite("q_axis", &ObstacleFilterConfig::q_axis)
      .def_readwrite("q_theta", &ObstacleFilterConfig::q_theta)
      .def_readwrite("sigma_velocity0", &ObstacleFilterConfig::sigma_velocity0)
      .def_readwrite("sigma_acceleration0", &ObstacleFilterConfig::sigma_acceleration0)
      .def_readwrite("initial_probability", &ObstacleFilterConfig::initial_probability)
      .def_readwrite("leave_rate", &ObstacleFilterConfig::leave_rate)
      .def_readwrite("single_model", &ObstacleFilterConfig::single_model,
                     "-1: the IMM of the three models; 0-2: that MotionModel alone.")
      .def_readwrite("min_axis", &ObstacleFilterConfig::min_axis)
      .def("validate", &ObstacleFilterConfig::validate, "Raise ValueError naming a bad field.");

  py::class_<TrackLifecycleConfig>(m, "TrackLifecycleConfig", "Track birth, confirmation, death.")
      .def(py::init<>())
      .def_readwrite("confirm_hits", &TrackLifecycleConfig::confirm_hits)
      .def_readwrite("tentative_timeout", &TrackLifecycleConfig::tentative_timeout)
      .def_readwrite("coast_timeout", &TrackLifecycleConfig::coast_timeout)
      .def("validate", &TrackLifecycleConfig::validate);

  m.def("obstacle_transition", &obstacle_transition, py::arg("dt"),
        "Transition matrix (9, 9) of eq. 32 over dt seconds.");
  m.def("obstacle_process_noise", &obstacle_process_noise, py::arg("model"), py::arg("dt"),
        py::arg("config"), "Process noise (9, 9) of a motion model over dt seconds.");
  m.def("theta_variance", &theta_variance, py::arg("a"), py::arg("b"), py::arg("config"),
        "Measurement variance of theta for an ellipse with semi-axes a, b.");
  m.def(
      "normalize_ellipse",
      [](const py::handle& e) {
        return EllipseVector(normalize_ellipse(as_ellipse(e, "ellipse")));
      },
      py::arg("ellipse"), "Ellipse (5,) in the contract form a >= b, theta in (-pi/2, pi/2].");
  m.def(
      "align_ellipse",
      [](const py::handle& e, double a, double b, double theta, const ObstacleFilterConfig& c) {
        return EllipseVector(align_ellipse(as_ellipse(e, "ellipse"), a, b, theta, c));
      },
      py::arg("ellipse"), py::arg("a_ref"), py::arg("b_ref"), py::arg("theta_ref"),
      py::arg("config"), "The labelling (5,) of ellipse nearest the reference shape.");

  py::class_<ObstacleFilter>(m, "ObstacleFilter", "IMM Kalman filter of one ellipse obstacle.")
      .def(py::init([](const ObstacleFilterConfig& config, const py::handle& z) {
             config.validate();
             return ObstacleFilter(config, as_ellipse(z, "measurement"));
           }),
           py::arg("config"), py::arg("measurement"))
      .def("predict", &ObstacleFilter::predict, py::arg("dt"))
      .def(
          "update",
          [](ObstacleFilter& f, const py::handle& z) { f.update(as_ellipse(z, "measurement")); },
          py::arg("measurement"))
      .def_property_readonly("state", &ObstacleFilter::state, "Combined state (9,).")
      .def_property_readonly("covariance", &ObstacleFilter::covariance,
                             "Combined covariance (9, 9).")
      .def_property_readonly("probabilities", &ObstacleFilter::probabilities,
                             "Model probabilities (3,): static, constant velocity, acceleration.")
      .def("model_state", &ObstacleFilter::model_state, py::arg("model"))
      .def("model_covariance", &ObstacleFilter::model_covariance, py::arg("model"))
      .def_property_readonly("ellipse", &ObstacleFilter::ellipse, "Current ellipse (5,).")
      .def_property_readonly("centre_sigma", &ObstacleFilter::centre_sigma,
                             "Std (m) of the next measured centre, worst direction.")
      .def(
          "predict_horizon",
          [](const ObstacleFilter& f, int steps, double dt, double inflate_sigmas,
             double growth_sigmas) {
            if (steps < 0) {
              throw py::value_error("steps must be >= 0");
            }
            py::array_t<double> out(
                {static_cast<py::ssize_t>(steps + 1), py::ssize_t{kEllipseDim}});
            f.predict_horizon(steps, dt, inflate_sigmas, out.mutable_data(), growth_sigmas);
            return out;
          },
          py::arg("steps"), py::arg("dt"), py::arg("inflate_sigmas") = 0.0,
          py::arg("growth_sigmas") = 0.0,
          "Ellipses (steps + 1, 5) at 0, dt, ..., steps * dt ahead.");

  py::class_<ObstacleTrackSet>(m, "ObstacleTrackSet", "All tracks of the scene in one container.")
      .def(py::init<const ObstacleFilterConfig&, const TrackLifecycleConfig&>(), py::arg("filter"),
           py::arg("lifecycle"))
      .def("advance", &ObstacleTrackSet::advance, py::arg("t"),
           py::call_guard<py::gil_scoped_release>())
      .def(
          "apply",
          [](ObstacleTrackSet& set, const py::handle& track_rows, const py::handle& det_rows,
             const py::handle& detections) {
            auto tr = as_rows(track_rows, "track_rows");
            auto dr = as_rows(det_rows, "det_rows");
            auto det = as_double_array(detections, "detections");
            require_shape(det, "detections", {-1, kEllipseDim});
            const int m = static_cast<int>(det.shape(0));
            const double* data = det.data();
            py::gil_scoped_release release;
            set.apply(tr, dr, data, m);
          },
          py::arg("track_rows"), py::arg("det_rows"), py::arg("detections"),
          "Apply the frame's association: detections (m, 5), rows (k,) of matched pairs.")
      .def(
          "gated_distances",
          [](const ObstacleTrackSet& set, const py::handle& detections, double d_max,
             double gate_sigmas, double outside) {
            auto det = as_double_array(detections, "detections");
            require_shape(det, "detections", {-1, kEllipseDim});
            const auto m = static_cast<py::ssize_t>(det.shape(0));
            py::array_t<double> out({static_cast<py::ssize_t>(set.size()), m});
            set.gated_distances(det.data(), static_cast<int>(m), d_max, gate_sigmas, outside,
                                out.mutable_data());
            return out;
          },
          py::arg("detections"), py::arg("d_max"), py::arg("gate_sigmas"), py::arg("outside"),
          "(n, m) centre distances from the tracks to detections (m, 5); pairs outside the gate "
          "hold `outside`.")
      .def("clear", &ObstacleTrackSet::clear)
      .def(
          "erase",
          [](ObstacleTrackSet& set, const py::handle& rows) { set.erase(as_rows(rows, "rows")); },
          py::arg("rows"), "Remove the tracks at rows (k,); the others keep their order.")
      .def_property_readonly("size", &ObstacleTrackSet::size)
      .def_property_readonly("has_time", &ObstacleTrackSet::has_time)
      .def_property_readonly("time", &ObstacleTrackSet::time)
      .def_property_readonly("next_id", &ObstacleTrackSet::next_id)
      .def(
          "statuses",
          [](const ObstacleTrackSet& set) {
            py::array_t<std::int8_t> out(set.size());
            auto o = out.mutable_unchecked<1>();
            for (int i = 0; i < set.size(); ++i) {
              o(i) = static_cast<std::int8_t>(set.status(i));
            }
            return out;
          },
          "Status (n,) of every track: 0 tentative, 1 confirmed, 2 coasting.")
      .def(
          "tracks",
          [](const ObstacleTrackSet& set) {
            const py::ssize_t n = set.size();
            py::array_t<std::int64_t> ids(n);
            py::array_t<std::int8_t> status(n);
            py::array_t<std::int32_t> hits(n);
            py::array_t<double> last_hit(n);
            py::array_t<double> states({n, py::ssize_t{kObstacleStateDim}});
            py::array_t<double> probabilities({n, py::ssize_t{kMotionModels}});
            for (int i = 0; i < set.size(); ++i) {
              ids.mutable_at(i) = set.id(i);
              status.mutable_at(i) = static_cast<std::int8_t>(set.status(i));
              hits.mutable_at(i) = set.hits(i);
              last_hit.mutable_at(i) = set.last_hit(i);
              const ObstacleState x = set.filter(i).state();
              for (int k = 0; k < kObstacleStateDim; ++k) {
                states.mutable_at(i, k) = x(k);
              }
              for (int k = 0; k < kMotionModels; ++k) {
                probabilities.mutable_at(i, k) = set.filter(i).probabilities()[k];
              }
            }
            return py::make_tuple(ids, status, hits, last_hit, states, probabilities);
          },
          "(ids (n,), status (n,), hits (n,), last_hit (n,), states (n, 9), "
          "probabilities (n, 3)) of every track.")
      // No defaults for inflate_sigmas and include_tentative: hexguide.TrackerConfig holds them.
      .def("predict", &predict_tracks, py::arg("steps"), py::arg("dt"), py::arg("inflate_sigmas"),
           py::arg("include_tentative"), py::arg("growth_sigmas"),
           "(ids (m,), ellipses (m, steps + 1, 5), velocities (m, 2), status (m,)) of the "
           "reported tracks.");
}

}  // namespace

HEXGUIDE_REGISTER_BINDINGS(tracking, bind_tracking);

}  // namespace hexguide::bindings
