// The local obstacle map (cpp/include/hexguide/local_map.hpp): ground reference, obstacle cells,
// the memory of static structure with ray clearing. Its grids are exposed as read-only numpy
// views of the map's own buffers, valid until its next update.
#include "hexguide/local_map.hpp"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>

#include "arrays.hpp"
#include "registry.hpp"

namespace hexguide::bindings {
namespace {

// The map and the lock that serialises calls on it (the GIL is released during an update).
struct PyLocalMap {
  explicit PyLocalMap(const LocalMapConfig& config) : map(config) {}
  LocalMap map;
  std::mutex lock;
};

template <typename T>
py::array grid_view(const py::object& owner, const PyLocalMap& self, const T* data) {
  const auto n = static_cast<py::ssize_t>(self.map.cells_per_side());
  py::array view(py::dtype::of<T>(), {n, n},
                 {n * static_cast<py::ssize_t>(sizeof(T)), static_cast<py::ssize_t>(sizeof(T))},
                 data, owner);
  py::detail::array_proxy(view.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return view;
}

py::array_t<std::int32_t> copy_cells(const std::vector<std::int32_t>& cells) {
  py::array_t<std::int32_t> out(static_cast<py::ssize_t>(cells.size()));
  std::copy(cells.begin(), cells.end(), out.mutable_data());
  return out;
}

py::dict update(PyLocalMap& self, const py::handle& points_obj, double robot_x, double robot_y) {
  if (!py::isinstance<py::array>(points_obj)) {
    throw py::type_error("points must be an (n, 3) float32 numpy array");
  }
  auto arr = py::reinterpret_borrow<py::array>(points_obj);
  if (!arr.dtype().is(py::dtype::of<float>())) {
    throw py::type_error("points must have dtype float32, got " +
                         std::string(py::str(arr.dtype())));
  }
  require_shape(arr, "points", {-1, 3});
  const auto points = py::array_t<float, py::array::c_style>::ensure(arr);
  LocalMapStats stats;
  {
    py::gil_scoped_release release;
    std::lock_guard<std::mutex> guard(self.lock);
    stats =
        self.map.update(points.data(), static_cast<std::size_t>(points.shape(0)), robot_x, robot_y);
  }
  py::dict out;
  out["known_cells"] = stats.known_cells;
  out["obstacle_cells"] = stats.obstacle_cells;
  out["structure_cells"] = stats.structure_cells;
  out["ground_records"] = stats.ground_records;
  out["remembered"] = stats.remembered;
  out["remembered_new"] = stats.remembered_new;
  out["cleared"] = stats.cleared;
  out["refused_moving"] = stats.refused_moving;
  out["footprint_cells"] = stats.footprint_cells;
  out["ray_edge_cells"] = stats.ray_edge_cells;
  out["ground_offset"] = stats.ground_offset;
  return out;
}

void bind_local_map(py::module_& m) {
  py::class_<LocalMapConfig>(m, "LocalMapConfig", "Parameters of the local obstacle map.")
      .def(py::init<>())
      .def_readwrite("size", &LocalMapConfig::size)
      .def_readwrite("resolution", &LocalMapConfig::resolution)
      .def_readwrite("sensor_height", &LocalMapConfig::sensor_height)
      .def_readwrite("step_height", &LocalMapConfig::step_height)
      .def_readwrite("tall_height", &LocalMapConfig::tall_height)
      .def_readwrite("edge_reach", &LocalMapConfig::edge_reach)
      .def_readwrite("max_slope", &LocalMapConfig::max_slope)
      .def_readwrite("roughness", &LocalMapConfig::roughness)
      .def_readwrite("ground_cell", &LocalMapConfig::ground_cell)
      .def_readwrite("ground_scans", &LocalMapConfig::ground_scans)
      .def_readwrite("memory_scans", &LocalMapConfig::memory_scans)
      .def_readwrite("free_scans", &LocalMapConfig::free_scans)
      .def_readwrite("structure_scans", &LocalMapConfig::structure_scans)
      .def_readwrite("clear_margin", &LocalMapConfig::clear_margin)
      .def_readwrite("footprint_radius", &LocalMapConfig::footprint_radius)
      .def_readwrite("edge_margin", &LocalMapConfig::edge_margin)
      .def(
          "validate", [](const LocalMapConfig& c) { c.validate(); },
          "Raise ValueError naming a bad field.");

  py::class_<PyLocalMap>(m, "LocalMap", "The local obstacle map; one update per scan.")
      .def(py::init<const LocalMapConfig&>(), py::arg("config"))
      .def("update", &update, py::arg("points"), py::arg("robot_x"), py::arg("robot_y"),
           R"doc(One scan of world-frame points (n, 3) float32 (z from the ground below the robot)
seen from above (robot_x, robot_y). Returns the scan's counters as a dict.)doc")
      .def(
          "reset",
          [](PyLocalMap& self) {
            std::lock_guard<std::mutex> guard(self.lock);
            self.map.reset();
          },
          "Forget the remembered ground and obstacles.")
      .def_property_readonly("origin",
                             [](const PyLocalMap& self) {
                               const GridGeometry& g = self.map.geometry();
                               return py::make_tuple(g.origin_x, g.origin_y);
                             })
      .def_property_readonly("cells",
                             [](const PyLocalMap& self) {
                               return static_cast<py::ssize_t>(self.map.cells_per_side());
                             })
      .def_property_readonly("elevation",
                             [](const py::object& owner) {
                               const auto& self = owner.cast<const PyLocalMap&>();
                               return grid_view(owner, self, self.map.elevation());
                             })
      .def_property_readonly("height",
                             [](const py::object& owner) {
                               const auto& self = owner.cast<const PyLocalMap&>();
                               return grid_view(owner, self, self.map.height());
                             })
      .def_property_readonly("binary",
                             [](const py::object& owner) {
                               const auto& self = owner.cast<const PyLocalMap&>();
                               py::array view = grid_view(owner, self, self.map.binary());
                               return view.view(py::str("bool"));
                             })
      .def_property_readonly(
          "obstacle_cells",
          [](const PyLocalMap& self) { return copy_cells(self.map.obstacle_cells()); })
      .def_property_readonly(
          "certain_cells",
          [](const PyLocalMap& self) { return copy_cells(self.map.certain_cells()); },
          "Flat indices of the obstacle cells that are obstacles on their own "
          "(an upright surface or a tall return in the cell).")
      .def_property_readonly(
          "structure_cells",
          [](const PyLocalMap& self) { return copy_cells(self.map.structure_cells()); },
          "Flat indices of the obstacle cells that are static structure: remembered cells "
          "that structure_scans scans or more saw as obstacles and none saw through.");
}

}  // namespace
}  // namespace hexguide::bindings

HEXGUIDE_REGISTER_BINDINGS(local_map, hexguide::bindings::bind_local_map);
