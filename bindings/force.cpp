// hexguide._core.RlsEstimator: the wrench estimator of the force-interaction loop.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <Eigen/Core>
#include <memory>
#include <mutex>
#include <string>

#include "arrays.hpp"
#include "hexguide/rls.hpp"
#include "registry.hpp"

namespace hexguide::bindings {
namespace {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// The estimator's optional arguments: None is its default, which RlsEstimator reads from an
// empty matrix, so an empty array must not pass for one. Sizes are checked, naming the
// argument, by RlsEstimator itself.
template <typename Array>
void require_not_empty(const Array& arr, const char* name) {
  if (arr.size() == 0) {
    throw py::value_error(std::string(name) + " must not be empty (None gives the default)");
  }
}

Eigen::MatrixXd matrix_or_empty(const py::object& obj, const char* name) {
  if (obj.is_none()) return Eigen::MatrixXd();
  auto arr = as_double_array(obj, name);
  require_shape(arr, name, {-1, -1});
  require_not_empty(arr, name);
  return Eigen::Map<const RowMatrix>(arr.data(), arr.shape(0), arr.shape(1));
}

Eigen::VectorXd vector_or_empty(const py::object& obj, const char* name) {
  if (obj.is_none()) return Eigen::VectorXd();
  auto arr = as_double_array(obj, name);
  require_shape(arr, name, {-1});
  require_not_empty(arr, name);
  return Eigen::Map<const Eigen::VectorXd>(arr.data(), arr.shape(0));
}

py::array_t<double> to_numpy(const Eigen::VectorXd& v) {
  py::array_t<double> out(v.size());
  std::copy(v.data(), v.data() + v.size(), out.mutable_data());
  return out;
}

py::array_t<double> to_numpy(const Eigen::MatrixXd& m) {
  py::array_t<double> out({m.rows(), m.cols()});
  Eigen::Map<RowMatrix>(out.mutable_data(), m.rows(), m.cols()) = m;
  return out;
}

// The estimator with the lock that serialises its calls: a large update runs without the GIL,
// so two threads sharing one estimator would otherwise be inside its state at once.
class SharedRls : public RlsEstimator {
 public:
  using RlsEstimator::RlsEstimator;

  // The lock, taken without blocking the interpreter: a thread that finds it held waits with
  // the GIL released, so the holder (which may need no GIL, or may be waiting for it after a
  // released update) can always finish.
  std::unique_lock<std::mutex> lock() const {
    std::unique_lock<std::mutex> guard(mutex_, std::try_to_lock);
    if (!guard.owns_lock()) {
      py::gil_scoped_release release;
      guard.lock();
    }
    return guard;
  }

 private:
  mutable std::mutex mutex_;
};

// A counter read under the estimator's lock.
template <typename Getter>
auto locked(Getter getter) {
  return [getter](const SharedRls& self) {
    const auto guard = self.lock();
    return (self.*getter)();
  };
}

// Below this many multiply-adds per update (dim^2 m + dim m^2 + m^3) the GIL is kept: at the
// hexapod's 24 x 24, about 10 us, releasing and taking it back would cost more than it frees.
constexpr double kReleaseGilFlops = 2.0e6;

void bind_force(py::module_& m) {
  py::class_<SharedRls>(m, "RlsEstimator", R"doc(
Recursive least squares with exponential forgetting and a measurement weight.

After samples (H_n, y_n), n = 1..N, the estimate minimises
``sum_n alpha^(N-n) ||y_n - H_n x||^2_D + alpha^N ||x - x_0||^2_(P_0^-1)``.
For the hexapod, H is the 24x24 generalised Jacobian transpose J^T (eq. 3), y is
tau_obs = tau_dyn - tau (eq. 4), and ``estimate[:6]`` is the base wrench (eq. 9).

Thread-safe: each estimator serialises its own calls with a lock; updates larger than about
2e6 multiply-adds (e.g. dim 100) run without the GIL.

Parameters
----------
dim : int
    Number of unknowns n (>= 1).
forgetting : float
    alpha in (0, 1]; 1 is ordinary least squares.
weight : (m, m) array, optional
    Measurement weight D, symmetric positive definite; fixes the measurement size m.
    None means D = I for samples of any size.
initial : (n,) array, optional
    Prior estimate x_0 (default zeros).
initial_covariance : (n, n) array, optional
    Prior covariance P_0, symmetric positive definite (default the identity).
)doc")
      .def(py::init([](int dim, double forgetting, const py::object& weight,
                       const py::object& initial, const py::object& initial_covariance) {
             if (dim < 1 || dim > RlsEstimator::kMaxDim) {
               // before the arrays are converted: nothing of that size is ever allocated
               throw py::value_error("dim must be in [1, " + std::to_string(RlsEstimator::kMaxDim) +
                                     "], got " + std::to_string(dim));
             }
             return std::make_unique<SharedRls>(
                 dim, forgetting, matrix_or_empty(weight, "weight"),
                 vector_or_empty(initial, "initial"),
                 matrix_or_empty(initial_covariance, "initial_covariance"));
           }),
           py::arg("dim"), py::arg("forgetting"), py::arg("weight") = py::none(),
           py::arg("initial") = py::none(), py::arg("initial_covariance") = py::none())
      .def(
          "update",
          [](SharedRls& self, const py::object& H, const py::object& y) {
            auto h = as_double_array(H, "H");
            const py::ssize_t rows = self.measurement_dim();
            require_shape(h, "H", {rows, self.dim()});
            if (h.shape(0) > RlsEstimator::kMaxDim) {
              throw py::value_error("H must have at most " + std::to_string(RlsEstimator::kMaxDim) +
                                    " rows, got " + std::to_string(h.shape(0)));
            }
            auto v = as_double_array(y, "y");
            require_shape(v, "y", {h.shape(0)});
            // numpy's C order is the transpose of Eigen's default: map it row-major. The arrays
            // are owned here (h, v), so they outlive the update whether or not it holds the GIL.
            const Eigen::Map<const RowMatrix> hm(h.data(), h.shape(0), h.shape(1));
            const Eigen::Map<const Eigen::VectorXd> vm(v.data(), v.shape(0));
            const double n = static_cast<double>(self.dim());
            const double mm = static_cast<double>(h.shape(0));
            const bool release = n * n * mm + n * mm * mm + mm * mm * mm >= kReleaseGilFlops;
            Eigen::VectorXd estimate;
            {
              const auto guard = self.lock();
              if (release) {
                py::gil_scoped_release unlocked;
                self.update(hm, vm);
                estimate = self.estimate();
              } else {
                self.update(hm, vm);
                estimate = self.estimate();
              }
            }
            return to_numpy(estimate);
          },
          py::arg("H"), py::arg("y"), R"doc(
Add one sample and return the new estimate.

Parameters
----------
H : (m, n) array
    Regressor (for the hexapod J^T, 24 x 24).
y : (m,) array
    Measurement (tau_obs).

Returns
-------
(n,) array
    The estimate after the sample. A sample with NaN/inf in H or y is rejected (counted in
    ``rejected_nonfinite``) and the estimate is returned unchanged.
)doc")
      .def(
          "reset",
          [](SharedRls& self) {
            const auto guard = self.lock();
            self.reset();
          },
          "Return to the prior estimate and covariance.")
      .def_property_readonly_static(
          "max_dim", [](const py::object&) { return RlsEstimator::kMaxDim; },
          "The most unknowns and measurements per sample an estimator takes.")
      .def_property_readonly("dim", &RlsEstimator::dim)
      .def_property_readonly("forgetting", &RlsEstimator::forgetting)
      .def_property_readonly(
          "estimate",
          [](const SharedRls& self) {
            const auto guard = self.lock();
            return to_numpy(self.estimate());
          },
          "(n,) current estimate (a copy).")
      .def_property_readonly(
          "covariance",
          [](const SharedRls& self) {
            const auto guard = self.lock();
            return to_numpy(self.covariance());
          },
          "(n, n) current covariance P (a copy), symmetric positive definite.")
      .def_property_readonly("accepted", locked(&RlsEstimator::accepted), "Samples used.")
      .def_property_readonly("rejected_nonfinite", locked(&RlsEstimator::rejected_nonfinite),
                             "Samples rejected for NaN/inf in H or y.")
      .def_property_readonly("rejected_numerical", locked(&RlsEstimator::rejected_numerical),
                             "Samples rejected because the innovation matrix was not SPD.")
      .def_property_readonly(
          "rejected",
          [](const SharedRls& self) {
            const auto guard = self.lock();
            return self.rejected_nonfinite() + self.rejected_numerical();
          },
          "All rejected samples.")
      .def_property_readonly("covariance_repairs", locked(&RlsEstimator::covariance_repairs),
                             "Updates after which P was rebuilt to stay positive definite.");
}

}  // namespace

HEXGUIDE_REGISTER_BINDINGS(force, bind_force);

}  // namespace hexguide::bindings
