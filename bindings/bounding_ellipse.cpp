// Minimum bounding ellipses: of a point set, and of every cluster of a label grid.
#include "hexguide/bounding_ellipse.hpp"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstdint>
#include <string>
#include <vector>

#include "arrays.hpp"
#include "hexguide/obstacle_cover.hpp"
#include "registry.hpp"

namespace hexguide::bindings {
namespace {

py::tuple min_bounding_ellipse_py(const py::handle& points) {
  const auto xy = as_double_array(points, "points");
  require_shape(xy, "points", {-1, 2});
  if (xy.shape(0) == 0) {
    throw py::value_error("points must hold at least one point, got shape (0,2)");
  }
  Ellipse e;
  {
    py::gil_scoped_release release;
    e = min_bounding_ellipse(xy.data(), static_cast<std::size_t>(xy.shape(0)));
  }
  return py::make_tuple(e.cx, e.cy, e.a, e.b, e.theta);
}

py::array_t<double> cluster_ellipses_py(const py::handle& labels, double x0, double y0,
                                        double resolution) {
  if (!py::isinstance<py::array>(labels)) {
    throw py::type_error("labels must be a numpy int32 array");
  }
  auto arr = py::reinterpret_borrow<py::array>(labels);
  if (!has_dtype<std::int32_t>(arr)) {
    throw py::type_error("labels must have dtype int32, got " + std::string(py::str(arr.dtype())));
  }
  if (arr.ndim() != 2) {
    throw py::value_error("labels must be a 2-D grid (rows, cols), got " +
                          std::to_string(arr.ndim()) + " dimensions");
  }
  const auto grid = py::array_t<std::int32_t, py::array::c_style>::ensure(arr);
  const std::int32_t* data = grid.data();
  const py::ssize_t rows = grid.shape(0);
  const py::ssize_t cols = grid.shape(1);
  std::vector<Ellipse> ellipses;
  {
    py::gil_scoped_release release;
    ellipses = cluster_ellipses(data, rows, cols, x0, y0, resolution);
  }
  py::array_t<double> out({static_cast<py::ssize_t>(ellipses.size()), py::ssize_t{5}});
  auto view = out.mutable_unchecked<2>();
  for (std::size_t i = 0; i < ellipses.size(); ++i) {
    const auto row = static_cast<py::ssize_t>(i);
    view(row, 0) = ellipses[i].cx;
    view(row, 1) = ellipses[i].cy;
    view(row, 2) = ellipses[i].a;
    view(row, 3) = ellipses[i].b;
    view(row, 4) = ellipses[i].theta;
  }
  return out;
}

py::tuple cover_clusters_py(const py::handle& labels, const py::handle& cells_obj, double x0,
                            double y0, double resolution, const CoverOptions& options) {
  if (!py::isinstance<py::array>(labels) || !py::isinstance<py::array>(cells_obj)) {
    throw py::type_error("labels and cells must be numpy int32 arrays");
  }
  auto arr = py::reinterpret_borrow<py::array>(labels);
  auto cells_arr = py::reinterpret_borrow<py::array>(cells_obj);
  if (!arr.dtype().is(py::dtype::of<std::int32_t>()) ||
      !cells_arr.dtype().is(py::dtype::of<std::int32_t>())) {
    throw py::type_error("labels and cells must have dtype int32");
  }
  if (arr.ndim() != 2 || cells_arr.ndim() != 1) {
    throw py::value_error("labels must be a 2-D grid and cells a 1-D array of flat indices");
  }
  const auto grid = py::array_t<std::int32_t, py::array::c_style>::ensure(arr);
  const auto cells = py::array_t<std::int32_t, py::array::c_style>::ensure(cells_arr);
  std::vector<CoveredEllipse> covered;
  CoverStats stats;
  {
    py::gil_scoped_release release;
    covered = cover_clusters(grid.data(), grid.shape(0), grid.shape(1), cells.data(),
                             static_cast<std::size_t>(cells.shape(0)), x0, y0, resolution, options,
                             &stats);
  }
  const auto m = static_cast<py::ssize_t>(covered.size());
  py::array_t<double> ellipses({m, py::ssize_t{5}});
  py::array_t<std::int32_t> cluster(m);
  py::array_t<std::int32_t> count(m);
  auto e = ellipses.mutable_unchecked<2>();
  for (py::ssize_t i = 0; i < m; ++i) {
    const CoveredEllipse& c = covered[static_cast<std::size_t>(i)];
    e(i, 0) = c.ellipse.cx;
    e(i, 1) = c.ellipse.cy;
    e(i, 2) = c.ellipse.a;
    e(i, 3) = c.ellipse.b;
    e(i, 4) = c.ellipse.theta;
    cluster.mutable_at(i) = c.cluster;
    count.mutable_at(i) = c.cells;
  }
  py::dict info;
  info["clusters"] = stats.clusters;
  info["splits"] = stats.splits;
  info["footprint_splits"] = stats.footprint_splits;
  info["over_ratio"] = stats.over_ratio;
  info["dropped"] = stats.dropped;
  info["cap_reached"] = stats.cap_reached;
  return py::make_tuple(ellipses, cluster, count, info);
}

void bind_bounding_ellipse(py::module_& m) {
  // Read by hexguide.PerceptionConfig for its defaults of max_area_ratio and max_ellipses.
  py::class_<CoverOptions>(m, "CoverOptions", "How clusters are covered by ellipses.")
      .def(py::init<>())
      .def_readwrite("max_area_ratio", &CoverOptions::max_area_ratio)
      .def_readwrite("min_cell", &CoverOptions::min_cell)
      .def_readwrite("min_split_length", &CoverOptions::min_split_length)
      .def_readwrite("max_ellipses", &CoverOptions::max_ellipses)
      .def_readwrite("footprint_x", &CoverOptions::footprint_x)
      .def_readwrite("footprint_y", &CoverOptions::footprint_y)
      .def_readwrite("footprint_radius", &CoverOptions::footprint_radius);
  m.def("cover_clusters", &cover_clusters_py, py::arg("labels"), py::arg("cells"), py::arg("x0"),
        py::arg("y0"), py::arg("resolution"), py::arg("options"),
        R"doc(Ellipses covering the clusters of a label grid, splitting long and non-convex ones.

Parameters
----------
labels : (rows, cols) int32 cluster labels (-1 free/noise).
cells : (n,) int32 flat indices of the occupied cells (only these are read).
x0, y0, resolution : the grid's outer corner and cell side (world frame).
options : CoverOptions: max_area_ratio (a piece is split while its ellipse's area exceeds this
    times its cells' area and the ellipse is longer than min_split_length), max_ellipses (the
    cap), and the robot's footprint disc, which no ellipse may reach.

Returns
-------
(ellipses (m, 5), cluster (m,) int32, cells (m,) int32, info dict) with the counters clusters,
splits, footprint_splits, over_ratio, dropped and cap_reached.)doc");
  m.def("min_bounding_ellipse", &min_bounding_ellipse_py, py::arg("points"),
        R"doc(Minimum-area ellipse containing every point.

Parameters
----------
points : array_like, shape (n, 2)
    Finite (x, y) coordinates, not all collinear.

Returns
-------
tuple of float
    (cx, cy, a, b, theta): centre, semi-axes a >= b > 0, angle of the a-axis in (-pi/2, pi/2].
)doc");
  m.def("cluster_ellipses", &cluster_ellipses_py, py::arg("labels"), py::arg("x0"), py::arg("y0"),
        py::arg("resolution"),
        R"doc(Minimum-area ellipse of every cluster, enclosing all four corners of its cells.

Parameters
----------
labels : ndarray, shape (rows, cols), int32
    -1 for free/noise cells, clusters numbered 0..n-1.
x0, y0 : float
    World coordinates of the grid's lower-left corner (cell [0, 0] spans [x0, x0 + res]).
resolution : float > 0
    Cell size.

Returns
-------
ndarray, shape (n, 5), float64
    Rows (cx, cy, a, b, theta) in world coordinates, row j for cluster j.
)doc");
}

}  // namespace
}  // namespace hexguide::bindings

HEXGUIDE_REGISTER_BINDINGS(bounding_ellipse, hexguide::bindings::bind_bounding_ellipse);
