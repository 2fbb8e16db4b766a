// Perception front end kernels: point-cloud crop, elevation grid, Sobel slope, eq. 24
// binarisation and (with PCL) voxel downsampling. Output buffers can be passed in and are
// written in place, so the per-frame pipeline allocates nothing.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <limits>
#include <string>
#include <tuple>

#include "arrays.hpp"
#include "hexguide/elevation_grid.hpp"
#include "hexguide/point_cloud.hpp"
#include "hexguide/sobel.hpp"
#include "registry.hpp"
#ifdef HEXGUIDE_WITH_PCL
#include "hexguide/pcl_adapter.hpp"
#endif

namespace hexguide::bindings {
namespace {

using Pair = std::tuple<double, double>;
using Triple = std::tuple<double, double, double>;

// An (n, 3) point array used in place when it is C-contiguous float32 or float64; any other real
// array is converted to float64 once.
struct Points {
  py::array keep;  // owns the memory `data` points into
  const void* data = nullptr;
  bool is_float = false;
  std::size_t n = 0;
};

Points points_of(const py::handle& obj, const char* name) {
  Points points;
  if (py::isinstance<py::array>(obj)) {
    auto arr = py::reinterpret_borrow<py::array>(obj);
    if (has_dtype<float>(arr)) {
      require_shape(arr, name, {-1, 3});
      auto f = py::array_t<float, py::array::c_style>::ensure(arr);
      points.keep = f;
      points.data = f.data();
      points.is_float = true;
      points.n = static_cast<std::size_t>(f.shape(0));
      return points;
    }
  }
  auto d = as_double_array(obj, name);
  require_shape(d, name, {-1, 3});
  points.keep = d;
  points.data = d.data();
  points.n = static_cast<std::size_t>(d.shape(0));
  return points;
}

// A 2-D float32 grid, used in place when C-contiguous float32, else converted once.
py::array_t<float, py::array::c_style> grid_of(const py::handle& obj, const char* name) {
  if (!py::isinstance<py::array>(obj)) {
    throw py::type_error(std::string(name) + " must be a 2-D numpy array of floats");
  }
  auto arr = py::reinterpret_borrow<py::array>(obj);
  require_real(arr, name);
  require_shape(arr, name, {-1, -1});
  return py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(arr);
}

bool overlap(const py::array& a, const py::array& b) {
  const auto* a0 = static_cast<const char*>(a.data());
  const auto* b0 = static_cast<const char*>(b.data());
  return a0 < b0 + b.nbytes() && b0 < a0 + a.nbytes();
}

void require_disjoint(const py::array& out, const py::array& in, const char* out_name,
                      const char* in_name) {
  if (out.nbytes() > 0 && in.nbytes() > 0 && overlap(out, in)) {
    throw py::value_error(std::string(out_name) + " must not share memory with " + in_name);
  }
}

GridGeometry geometry_of(const Pair& origin, double resolution, py::ssize_t ny, py::ssize_t nx) {
  GridGeometry geometry;
  geometry.origin_x = std::get<0>(origin);
  geometry.origin_y = std::get<1>(origin);
  geometry.resolution = resolution;
  geometry.nx = nx;
  geometry.ny = ny;
  validate(geometry);
  return geometry;
}

py::tuple crop(const py::handle& points_obj, const Triple& pose, const Pair& center, double size,
               double z_min, double z_max, const py::object& out_obj) {
  const Points points = points_of(points_obj, "points");
  auto out = output_array<float>(out_obj, "out", static_cast<py::ssize_t>(points.n), 3);
  if (!out_obj.is_none()) {
    require_disjoint(out, points.keep, "out", "points");
  }
  const Pose2D p{std::get<0>(pose), std::get<1>(pose), std::get<2>(pose)};
  CropBox box;
  box.center_x = std::get<0>(center);
  box.center_y = std::get<1>(center);
  box.size = size;
  box.z_min = z_min;
  box.z_max = z_max;
  float* dst = out.mutable_data();
  CropStats stats;
  {
    py::gil_scoped_release release;
    stats = points.is_float
                ? crop_to_world(static_cast<const float*>(points.data), points.n, 3, p, box, dst)
                : crop_to_world(static_cast<const double*>(points.data), points.n, 3, p, box, dst);
  }
  // A view of the kept rows; it keeps `out` alive.
  py::array kept(
      py::dtype::of<float>(), {static_cast<py::ssize_t>(stats.kept), static_cast<py::ssize_t>(3)},
      {static_cast<py::ssize_t>(3 * sizeof(float)), static_cast<py::ssize_t>(sizeof(float))}, dst,
      out);
  return py::make_tuple(kept,
                        py::make_tuple(stats.input, stats.non_finite, stats.outside, stats.kept));
}

std::size_t accumulate(const py::handle& points_obj, const Pair& origin, double resolution,
                       const py::object& grid_obj, float z_accept) {
  const Points points = points_of(points_obj, "points");
  if (grid_obj.is_none()) {
    throw py::type_error("grid must be a float32 numpy array");
  }
  auto grid = output_array<float>(grid_obj, "grid", -1, -1);
  require_disjoint(grid, points.keep, "grid", "points");
  const GridGeometry geometry = geometry_of(origin, resolution, grid.shape(0), grid.shape(1));
  Eigen::Map<ElevationMatrix> cells(grid.mutable_data(), grid.shape(0), grid.shape(1));
  py::gil_scoped_release release;
  return points.is_float ? accumulate_max(static_cast<const float*>(points.data), points.n, 3,
                                          geometry, cells, z_accept)
                         : accumulate_max(static_cast<const double*>(points.data), points.n, 3,
                                          geometry, cells, z_accept);
}

py::array_t<float> elevation(const py::handle& points_obj, const Pair& origin, double resolution,
                             const std::tuple<py::ssize_t, py::ssize_t>& shape) {
  const Points points = points_of(points_obj, "points");
  const GridGeometry geometry =
      geometry_of(origin, resolution, std::get<0>(shape), std::get<1>(shape));
  py::array_t<float, py::array::c_style> grid({geometry.ny, geometry.nx});
  Eigen::Map<ElevationMatrix> cells(grid.mutable_data(), geometry.ny, geometry.nx);
  {
    py::gil_scoped_release release;
    reset_elevation(cells);
    if (points.is_float) {
      accumulate_max(static_cast<const float*>(points.data), points.n, 3, geometry, cells);
    } else {
      accumulate_max(static_cast<const double*>(points.data), points.n, 3, geometry, cells);
    }
  }
  return grid;
}

py::array_t<float> sobel(const py::handle& elevation_obj, double resolution,
                         const py::object& out_obj) {
  const auto q = grid_of(elevation_obj, "elevation");
  auto out = output_array<float>(out_obj, "out", q.shape(0), q.shape(1));
  require_disjoint(out, q, "out", "elevation");
  Eigen::Map<const ElevationMatrix> qm(q.data(), q.shape(0), q.shape(1));
  Eigen::Map<ElevationMatrix> sm(out.mutable_data(), q.shape(0), q.shape(1));
  {
    py::gil_scoped_release release;
    sobel_gradient(qm, resolution, sm);
  }
  return out;
}

py::array_t<bool> binary(const py::handle& elevation_obj, const py::handle& gradient_obj,
                         float q_th, float s_th, const py::object& out_obj) {
  const auto q = grid_of(elevation_obj, "elevation");
  const auto s = grid_of(gradient_obj, "gradient");
  if (s.shape(0) != q.shape(0) || s.shape(1) != q.shape(1)) {
    throw py::value_error("gradient must have the shape of elevation");
  }
  auto out = output_array<bool>(out_obj, "out", q.shape(0), q.shape(1));
  Eigen::Map<const ElevationMatrix> qm(q.data(), q.shape(0), q.shape(1));
  Eigen::Map<const ElevationMatrix> sm(s.data(), q.shape(0), q.shape(1));
  // numpy bools are single bytes holding 0 or 1, which is what the kernel writes.
  Eigen::Map<BinaryMatrix> gm(reinterpret_cast<std::uint8_t*>(out.mutable_data()), q.shape(0),
                              q.shape(1));
  {
    py::gil_scoped_release release;
    binarize(qm, sm, q_th, s_th, gm);
  }
  return out;
}

std::size_t gradient_binary(const py::handle& elevation_obj, double resolution, float q_th,
                            float s_th, const py::object& gradient_obj,
                            const py::object& binary_obj) {
  const auto q = grid_of(elevation_obj, "elevation");
  if (gradient_obj.is_none() || binary_obj.is_none()) {
    throw py::type_error("gradient and binary output arrays are required");
  }
  auto s = output_array<float>(gradient_obj, "gradient", q.shape(0), q.shape(1));
  auto g = output_array<bool>(binary_obj, "binary", q.shape(0), q.shape(1));
  require_disjoint(s, q, "gradient", "elevation");
  require_disjoint(g, q, "binary", "elevation");
  require_disjoint(g, s, "binary", "gradient");
  Eigen::Map<const ElevationMatrix> qm(q.data(), q.shape(0), q.shape(1));
  Eigen::Map<ElevationMatrix> sm(s.mutable_data(), q.shape(0), q.shape(1));
  Eigen::Map<BinaryMatrix> gm(reinterpret_cast<std::uint8_t*>(g.mutable_data()), q.shape(0),
                              q.shape(1));
  py::gil_scoped_release release;
  return gradient_and_binarize(qm, resolution, q_th, s_th, sm, gm);
}

py::array_t<float> ground(const py::handle& points_obj, const Pair& origin, double resolution,
                          const std::tuple<py::ssize_t, py::ssize_t>& shape, float z_max) {
  const Points points = points_of(points_obj, "points");
  if (!points.is_float) {
    throw py::type_error("points must have dtype float32");
  }
  const GridGeometry geometry =
      geometry_of(origin, resolution, std::get<0>(shape), std::get<1>(shape));
  PointMatrixF records(static_cast<Eigen::Index>(points.n), 3);
  std::size_t count = 0;
  {
    py::gil_scoped_release release;
    count = compact_ground(static_cast<const float*>(points.data), points.n, geometry, z_max,
                           records.data());
  }
  py::array_t<float, py::array::c_style> out({static_cast<py::ssize_t>(count), py::ssize_t{3}});
  std::copy(records.data(), records.data() + 3 * count, out.mutable_data());
  return out;
}

#ifdef HEXGUIDE_WITH_PCL
py::array_t<float> voxel(const py::handle& points_obj, float leaf_size) {
  const Points points = points_of(points_obj, "points");
  PointMatrixF out;
  {
    py::gil_scoped_release release;
    PclCloud cloud;
    cloud.resize(points.n);
    for (std::size_t i = 0; i < points.n; ++i) {
      auto& p = cloud.points[i];
      if (points.is_float) {
        const float* src = static_cast<const float*>(points.data) + 3 * i;
        p = pcl::PointXYZ(src[0], src[1], src[2]);
      } else {
        const double* src = static_cast<const double*>(points.data) + 3 * i;
        p = pcl::PointXYZ(static_cast<float>(src[0]), static_cast<float>(src[1]),
                          static_cast<float>(src[2]));
      }
    }
    PclCloud filtered;
    voxel_downsample(cloud, leaf_size, filtered);
    out = from_pcl(filtered);
  }
  py::array_t<float, py::array::c_style> result(
      {static_cast<py::ssize_t>(out.rows()), static_cast<py::ssize_t>(3)});
  std::copy(out.data(), out.data() + out.size(), result.mutable_data());
  return result;
}
#endif

void bind_perception(py::module_& m) {
  // Read by hexguide.PerceptionConfig for its defaults of window_size, z_min and z_max.
  py::class_<CropBox>(m, "CropBox", "The local map's window and height band (m).")
      .def(py::init<>())
      .def_readwrite("center_x", &CropBox::center_x)
      .def_readwrite("center_y", &CropBox::center_y)
      .def_readwrite("size", &CropBox::size)
      .def_readwrite("z_min", &CropBox::z_min)
      .def_readwrite("z_max", &CropBox::z_max)
      .def(
          "validate", [](const CropBox& box) { validate(box); },
          "Raise ValueError naming a bad field.");

  m.def("crop_to_world", &crop, py::arg("points"), py::arg("pose"), py::arg("center"),
        py::arg("size"), py::arg("z_min"), py::arg("z_max"), py::arg("out") = py::none(),
        R"doc(Move body-frame points into the world frame and crop them to the local map.

Parameters
----------
points : (n, 3) float32 or float64 array, body frame (z above the ground).
pose : (x, y, theta) of the robot in the world frame.
center : (x, y) of the square window, world frame; size its side in metres.
z_min, z_max : the kept band of heights (inclusive).
out : optional (n, 3) float32 C-contiguous buffer, reused between calls.

Returns
-------
(kept, (n_input, n_non_finite, n_outside, n_kept)) where kept is an (n_kept, 3) float32 view of
the world-frame points that are inside, in input order. NaN/inf rows are counted, not errors.)doc");

  m.def("accumulate_max", &accumulate, py::arg("points"), py::arg("origin"), py::arg("resolution"),
        py::arg("grid"), py::arg("z_accept") = std::numeric_limits<float>::infinity(),
        R"doc(Raise each cell of `grid` (ny, nx) float32, in place, to the highest z of the
world-frame points (n, 3) that fall in it and have z <= z_accept; NaN cells count as empty.
Cell (iy, ix) = (floor((y - origin[1]) / resolution), floor((x - origin[0]) / resolution)).
Returns the number of points binned.)doc");

  m.def("elevation_grid", &elevation, py::arg("points"), py::arg("origin"), py::arg("resolution"),
        py::arg("shape"),
        R"doc(A new (ny, nx) = shape float32 grid of the highest z per cell of the world-frame
points (n, 3); NaN where no point fell.)doc");

  m.def("sobel_gradient", &sobel, py::arg("elevation"), py::arg("resolution"),
        py::arg("out") = py::none(),
        R"doc(Slope magnitude (m/m) of an (ny, nx) elevation grid:
hypot(sobel_x, sobel_y) / (8 resolution), edge cells repeated at the border, NaN wherever the
3x3 stencil touches a NaN cell. Returns a float32 (ny, nx) array (`out` if given).)doc");

  m.def("binarize", &binary, py::arg("elevation"), py::arg("gradient"), py::arg("q_th"),
        py::arg("s_th"), py::arg("out") = py::none(),
        R"doc(Eq. 24 as an OR: (elevation > q_th) | (gradient > s_th), False where elevation is
NaN. Both inputs (ny, nx); returns a bool (ny, nx) array (`out` if given).)doc");

  m.def("gradient_and_binarize", &gradient_binary, py::arg("elevation"), py::arg("resolution"),
        py::arg("q_th"), py::arg("s_th"), py::arg("gradient"), py::arg("binary"),
        R"doc(sobel_gradient and binarize in one pass, writing the float32 `gradient` and bool
`binary` (ny, nx) buffers in place. Returns the number of obstacle cells.)doc");

  m.def(
      "centered_grid",
      [](double cx, double cy, double size, double resolution) {
        const GridGeometry g = centered_grid(cx, cy, size, resolution);
        return py::make_tuple(g.origin_x, g.origin_y, g.nx);
      },
      py::arg("center_x"), py::arg("center_y"), py::arg("size"), py::arg("resolution"),
      R"doc(Geometry of the square local map around (center_x, center_y): returns
(origin_x, origin_y, n) with n = round(size / resolution) cells a side and the origin snapped to a
multiple of the resolution.)doc");

  m.def("compact_ground", &ground, py::arg("points"), py::arg("origin"), py::arg("resolution"),
        py::arg("shape"), py::arg("z_max"),
        R"doc(The sliding window's record of a scan: of the world-frame (n, 3) float32 points with
z <= z_max inside the (ny, nx) = shape grid, each run of consecutive points in one cell becomes
one row (cell centre x, y, highest z). Binning the rows gives the same per-cell maxima as binning
the points. Returns an (m, 3) float32 array.)doc");

#ifdef HEXGUIDE_WITH_PCL
  m.def("voxel_downsample", &voxel, py::arg("points"), py::arg("leaf_size"),
        R"doc(pcl::VoxelGrid with a cubic leaf: one centroid per occupied voxel of the (n, 3)
points; non-finite rows are dropped. Returns an (m, 3) float32 array.)doc");
#endif
}

}  // namespace

HEXGUIDE_REGISTER_BINDINGS(perception, bind_perception);

}  // namespace hexguide::bindings
