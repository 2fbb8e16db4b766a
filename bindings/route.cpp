// hexguide._core.route_astar / route_connected: the global route's grid search.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

#include "arrays.hpp"
#include "hexguide/route_astar.hpp"
#include "registry.hpp"

namespace hexguide::bindings {
namespace {

// The Python wrapper hands over a C-contiguous bool grid; anything else is a programming error
// of the caller and is refused rather than copied.
py::array free_grid(const py::handle& obj) {
  if (!py::isinstance<py::array>(obj)) {
    throw py::type_error("free must be a numpy array of bool");
  }
  auto arr = py::reinterpret_borrow<py::array>(obj);
  if (arr.dtype().kind() != 'b') {
    throw py::type_error("free must have dtype bool, got " + std::string(py::str(arr.dtype())));
  }
  require_shape(arr, "free", {-1, -1});
  if (!(arr.flags() & py::array::c_style)) {
    throw py::value_error("free must be C-contiguous");
  }
  return arr;
}

GridCell cell(const std::pair<std::int64_t, std::int64_t>& c) { return {c.first, c.second}; }

void bind_route(py::module_& m) {
  m.def(
      "route_astar",
      [](const py::handle& free, const std::pair<std::int64_t, std::int64_t>& start,
         const std::pair<std::int64_t, std::int64_t>& goal,
         const std::string& method) -> py::tuple {
        if (method != "jps" && method != "astar") {
          throw py::value_error("method must be 'jps' or 'astar', got '" + method + "'");
        }
        const py::array grid = free_grid(free);
        const auto* cells = static_cast<const std::uint8_t*>(grid.data());
        AstarResult result;
        {
          // Up to tens of milliseconds on a large map.
          py::gil_scoped_release release;
          const auto search = method == "jps" ? jump_point_search : astar_grid;
          result = search(cells, grid.shape(0), grid.shape(1), cell(start), cell(goal));
        }
        if (!result.found) {
          return py::make_tuple(py::none(), std::numeric_limits<double>::infinity(),
                                result.expanded);
        }
        py::array_t<std::int64_t> path(
            {static_cast<py::ssize_t>(result.cells.size()), static_cast<py::ssize_t>(2)});
        auto out = path.mutable_unchecked<2>();
        for (std::size_t i = 0; i < result.cells.size(); ++i) {
          out(static_cast<py::ssize_t>(i), 0) = result.cells[i].iy;
          out(static_cast<py::ssize_t>(i), 1) = result.cells[i].ix;
        }
        return py::make_tuple(path, result.cost, result.expanded);
      },
      py::arg("free"), py::arg("start"), py::arg("goal"), py::arg("method") = "jps",
      R"doc(Shortest 8-connected path without corner cutting on free[iy, ix] (bool, C order).

method: "jps" (jump point search, the default) or "astar" (plain A*, every cell expanded).
Returns (cells (n, 2) int64 from start to goal or None, cost in cells or inf, expanded cells).
Releases the GIL during the search.)doc");
  m.def(
      "route_connected",
      [](const py::handle& free, const std::pair<std::int64_t, std::int64_t>& start,
         const std::pair<std::int64_t, std::int64_t>& goal) {
        const py::array grid = free_grid(free);
        const auto* cells = static_cast<const std::uint8_t*>(grid.data());
        py::gil_scoped_release release;
        return grid_connected(cells, grid.shape(0), grid.shape(1), cell(start), cell(goal));
      },
      py::arg("free"), py::arg("start"), py::arg("goal"),
      "True when goal is reachable from start under route_astar's moves.");
}

}  // namespace

HEXGUIDE_REGISTER_BINDINGS(route, bind_route);

}  // namespace hexguide::bindings
