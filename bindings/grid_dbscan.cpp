// Grid DBSCAN: occupancy grid (bool/uint8, 2-D) -> int32 cluster labels.
#include "hexguide/grid_dbscan.hpp"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <limits>
#include <mutex>
#include <string>
#include <utility>

#include "arrays.hpp"
#include "registry.hpp"

namespace hexguide::bindings {
namespace {

// A 2-D byte grid whose rows are contiguous; views with unit column stride (e.g. crops) are used
// in place, anything else is copied once.
py::array occupancy_grid(const py::handle& obj) {
  if (!py::isinstance<py::array>(obj)) {
    throw py::type_error("occupancy must be a numpy array of bool or uint8");
  }
  auto arr = py::reinterpret_borrow<py::array>(obj);
  const auto dtype = arr.dtype();
  const bool is_bool = dtype.kind() == 'b';
  const bool is_uint8 = dtype.kind() == 'u' && dtype.itemsize() == 1;
  if (!is_bool && !is_uint8) {
    throw py::type_error("occupancy must have dtype bool or uint8, got " +
                         std::string(py::str(dtype)));
  }
  if (arr.ndim() != 2) {
    throw py::value_error("occupancy must be a 2-D grid (rows, cols), got " +
                          std::to_string(arr.ndim()) + " dimensions");
  }
  // Before any copy: a broadcast view of one byte can stand for gigabytes of cells.
  check_grid_size(arr.shape(0), arr.shape(1));
  if (arr.shape(1) > 1 && arr.strides(1) != 1) {
    return py::array::ensure(arr, py::array::c_style);
  }
  if (arr.shape(0) > 1 && arr.strides(0) < arr.shape(1)) {
    return py::array::ensure(arr, py::array::c_style);
  }
  return arr;
}

py::array_t<std::int32_t> run_clusterer(GridDbscan& clusterer, const py::handle& occupancy,
                                        const py::object& out, std::mutex* lock,
                                        const py::object& core, std::int32_t* clusters = nullptr,
                                        const py::object& stale = py::none()) {
  const py::array grid = occupancy_grid(occupancy);
  const py::ssize_t rows = grid.shape(0);
  const py::ssize_t cols = grid.shape(1);
  auto labels = output_array<std::int32_t>(out, "out", rows, cols);
  // `stale`: the only cells of `out` that may hold anything but -1 (the cells an earlier
  // labelling of the same grid set); they are reset and the rest of `out` is not rewritten.
  py::array_t<std::int32_t, py::array::c_style> stale_cells;
  const bool labels_free = !stale.is_none();
  if (labels_free) {
    if (out.is_none()) {
      throw py::value_error("stale needs out: the grid whose other cells already hold -1");
    }
    if (!py::isinstance<py::array>(stale)) {
      throw py::type_error("stale must be a numpy int32 array of flat indices");
    }
    auto stale_arr = py::reinterpret_borrow<py::array>(stale);
    if (!stale_arr.dtype().is(py::dtype::of<std::int32_t>()) || stale_arr.ndim() != 1) {
      throw py::type_error("stale must be a 1-D int32 array of flat indices");
    }
    stale_cells = py::array_t<std::int32_t, py::array::c_style>::ensure(stale_arr);
    const std::int32_t* data = stale_cells.data();
    for (py::ssize_t i = 0; i < stale_cells.shape(0); ++i) {
      if (data[i] < 0 || data[i] >= rows * cols) {
        throw py::value_error("stale must hold flat indices into the grid");
      }
    }
  }
  std::uint8_t* core_data = nullptr;
  if (!core.is_none()) {
    // numpy bools are single bytes holding 0 or 1, which is what the kernel writes.
    core_data = reinterpret_cast<std::uint8_t*>(
        output_array<bool>(core, "core", rows, cols).mutable_data());
  }
  const auto* cells = static_cast<const std::uint8_t*>(grid.data());
  std::int32_t* label_data = labels.mutable_data();
  const py::ssize_t stride = rows > 1 ? grid.strides(0) : cols;
  {
    py::gil_scoped_release release;
    std::unique_lock<std::mutex> guard;
    if (lock != nullptr) {
      guard = std::unique_lock<std::mutex>(*lock);
    }
    if (labels_free) {
      const std::int32_t* data = stale_cells.data();
      for (py::ssize_t i = 0; i < stale_cells.shape(0); ++i) {
        label_data[data[i]] = -1;
      }
    }
    const GridDbscanStats stats =
        clusterer.run(cells, rows, cols, label_data, stride, core_data, labels_free);
    if (clusters != nullptr) {
      *clusters = stats.num_clusters;
    }
  }
  return labels;
}

// A clusterer with its own lock, so sharing one between Python threads is safe.
struct SharedGridDbscan {
  GridDbscan clusterer;
  std::mutex lock;
  std::int32_t clusters = 0;  // of the last call
  SharedGridDbscan(int k, int min_pts) : clusterer(k, min_pts) {}
};

void bind_grid_dbscan(py::module_& m) {
  m.def(
      "grid_dbscan",
      [](const py::handle& occupancy, int k, int min_pts, const py::object& out,
         const py::object& core) {
        // One workspace per thread keeps repeated calls free of grid-sized allocations.
        thread_local GridDbscan clusterer;
        clusterer.set_parameters(k, min_pts);
        return run_clusterer(clusterer, occupancy, out, nullptr, core);
      },
      py::arg("occupancy"), py::arg("k") = 1, py::arg("min_pts") = 3, py::arg("out") = py::none(),
      py::arg("core") = py::none(),
      R"doc(Grid DBSCAN of an occupancy grid.

Parameters
----------
occupancy : ndarray, shape (rows, cols), bool or uint8
    Non-zero cells are occupied.
k : int >= 1
    Neighbourhood reach in cells: the (2k+1) x (2k+1) block around a cell.
min_pts : int >= 1
    A cell is core when its block holds at least min_pts occupied cells (itself included).
out : ndarray, shape (rows, cols), int32, optional
    Written in place and returned.
core : ndarray, shape (rows, cols), bool, optional
    Receives the core-cell mask.

Returns
-------
ndarray, shape (rows, cols), int32
    -1 for free and noise cells, 0..n-1 for clusters in raster order of their first core cell.
)doc");

  m.def(
      "adopt_noise",
      [](const py::object& labels, const py::handle& cells_obj, std::int32_t reach,
         std::int32_t clusters, std::pair<double, double> centre, double max_range) {
        auto grid = output_array<std::int32_t>(labels, "labels", -1, -1);
        if (!py::isinstance<py::array>(cells_obj)) {
          throw py::type_error("cells must be a numpy int32 array");
        }
        auto cells_arr = py::reinterpret_borrow<py::array>(cells_obj);
        if (!cells_arr.dtype().is(py::dtype::of<std::int32_t>()) || cells_arr.ndim() != 1) {
          throw py::type_error("cells must be a 1-D int32 array of flat indices");
        }
        const auto cells = py::array_t<std::int32_t, py::array::c_style>::ensure(cells_arr);
        std::int32_t* data = grid.mutable_data();
        const py::ssize_t rows = grid.shape(0);
        const py::ssize_t cols = grid.shape(1);
        py::gil_scoped_release release;
        return adopt_noise(data, rows, cols, cells.data(), static_cast<std::size_t>(cells.shape(0)),
                           reach, clusters, centre.first, centre.second, max_range);
      },
      py::arg("labels"), py::arg("cells"), py::arg("reach"), py::arg("clusters"),
      py::arg("centre") = std::pair<double, double>(0.0, 0.0),
      py::arg("max_range") = std::numeric_limits<double>::infinity(),
      R"doc(Keeps the listed noise cells of a grid DBSCAN labelling (in place): each listed cell
labelled -1 joins the cluster of the nearest labelled cell within `reach` cells, or starts a
new cluster numbered from `clusters` (the labelling's cluster count), if its centre lies within
`max_range` cells of `centre` (column, row, in cells from the grid's corner). Returns the count
after.)doc");

  py::class_<SharedGridDbscan>(m, "GridDbscan", "Grid DBSCAN with a workspace kept across calls.")
      .def(py::init<int, int>(), py::arg("k") = 1, py::arg("min_pts") = 3)
      .def_property_readonly("k", [](const SharedGridDbscan& self) { return self.clusterer.k(); })
      .def_property_readonly(
          "clusters", [](const SharedGridDbscan& self) { return self.clusters; },
          "Clusters found by the last call.")
      .def_property_readonly("min_pts",
                             [](const SharedGridDbscan& self) { return self.clusterer.min_pts(); })
      .def(
          "__call__",
          [](SharedGridDbscan& self, const py::handle& occupancy, const py::object& out,
             const py::object& core, const py::object& stale) {
            return run_clusterer(self.clusterer, occupancy, out, &self.lock, core, &self.clusters,
                                 stale);
          },
          py::arg("occupancy"), py::arg("out") = py::none(), py::arg("core") = py::none(),
          py::arg("stale") = py::none(),
          "Labels (rows, cols) int32 of an occupancy grid (rows, cols) bool/uint8; see "
          "grid_dbscan. With `stale` (int32 flat indices), `out` holds -1 everywhere but at "
          "those cells, and only they and the occupied cells are written.");
}

}  // namespace
}  // namespace hexguide::bindings

HEXGUIDE_REGISTER_BINDINGS(grid_dbscan, hexguide::bindings::bind_grid_dbscan);
