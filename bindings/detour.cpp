// hexguide._core.detour_blocked_cells: the detour's grid of cells too close to a static obstacle.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include "arrays.hpp"
#include "hexguide/detour_grid.hpp"
#include "registry.hpp"

namespace hexguide::bindings {
namespace {

// Beyond this many cells a side the grid is not a detour's (planning/detour.py caps it at 2001).
constexpr std::int64_t kMaxHalfCells = 5000;

void bind_detour(py::module_& m) {
  m.def(
      "detour_blocked_cells",
      [](double x, double y, double heading, double spacing, std::int64_t n,
         const py::handle& ellipses, double limit) {
        if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(heading)) {
          throw py::value_error("x, y and heading must be finite");
        }
        if (!(spacing > 0.0) || !std::isfinite(spacing)) {
          throw py::value_error("spacing must be finite and > 0, got " + std::to_string(spacing));
        }
        if (n < 0 || n > kMaxHalfCells) {
          throw py::value_error("n must be in [0, " + std::to_string(kMaxHalfCells) + "], got " +
                                std::to_string(n));
        }
        if (std::isnan(limit) || std::isinf(limit)) {
          throw py::value_error("limit must be finite");
        }
        auto e = as_double_array(ellipses, "ellipses");
        require_shape(e, "ellipses", {-1, 5});
        const auto* data = e.data();
        for (py::ssize_t k = 0; k < e.shape(0); ++k) {
          const double* row = data + 5 * k;
          for (int c = 0; c < 5; ++c) {
            if (!std::isfinite(row[c])) {
              throw py::value_error("ellipses must be finite");
            }
          }
          if (!(row[2] > 0.0) || !(row[3] > 0.0)) {
            throw py::value_error("ellipses' axes must be > 0");
          }
        }
        const auto side = static_cast<py::ssize_t>(2 * n + 1);
        py::array_t<bool> blocked({side, side});
        auto* out = reinterpret_cast<std::uint8_t*>(blocked.mutable_data());
        std::fill(out, out + side * side, std::uint8_t{0});
        const DetourGrid grid{x, y, heading, spacing, n};
        {
          py::gil_scoped_release release;
          detour_blocked_cells(grid, data, e.shape(0), limit, out);
        }
        return blocked;
      },
      py::arg("x"), py::arg("y"), py::arg("heading"), py::arg("spacing"), py::arg("n"),
      py::arg("ellipses"), py::arg("limit"),
      R"doc(Cells of the detour's grid closer than limit to an ellipse (cx, cy, a, b, theta).

The grid is (2 n + 1, 2 n + 1), row j across the push (j = n on its line, larger to its left),
column i along it from the robot at (x, y): cell (j, i) is centred at
(x, y) + i spacing u + (j - n) spacing l, u = (cos heading, sin heading), l its left normal.
Returns a bool array; releases the GIL.)doc");
}

}  // namespace

HEXGUIDE_REGISTER_BINDINGS(detour, bind_detour);

}  // namespace hexguide::bindings
