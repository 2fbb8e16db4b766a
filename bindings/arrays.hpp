// Argument checks shared by the binding files: every array argument is checked here so the
// error names the argument and says what was expected.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstddef>
#include <string>

namespace hexguide::bindings {

namespace py = pybind11;

// Throws TypeError unless `arr` holds real numbers (float, signed or unsigned integer dtype).
inline void require_real(const py::array& arr, const char* name) {
  const char kind = arr.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u') {
    throw py::type_error(std::string(name) + " must hold real numbers, got dtype " +
                         std::string(py::str(arr.dtype())));
  }
}

// A C-contiguous float64 view of `obj`; converts other real dtypes, rejects the rest.
inline py::array_t<double, py::array::c_style> as_double_array(const py::handle& obj,
                                                               const char* name) {
  if (!py::isinstance<py::array>(obj) && !py::isinstance<py::sequence>(obj)) {
    throw py::type_error(std::string(name) + " must be an array-like of numbers");
  }
  auto arr = py::array::ensure(obj);
  if (!arr) {
    throw py::type_error(std::string(name) + " could not be converted to an array");
  }
  require_real(arr, name);
  return py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(arr);
}

// Throws ValueError unless `arr` has `ndim` dimensions; a negative entry in `shape`
// accepts any size along that axis.
template <typename Array>
void require_shape(const Array& arr, const char* name, std::initializer_list<py::ssize_t> shape) {
  const auto ndim = static_cast<py::ssize_t>(shape.size());
  auto describe = [&]() {
    std::string expected = "(";
    py::ssize_t i = 0;
    for (auto s : shape) {
      expected += s < 0 ? std::string("n") : std::to_string(s);
      expected += (++i < ndim || ndim == 1) ? "," : "";
    }
    expected += ")";
    std::string got = "(";
    for (py::ssize_t d = 0; d < arr.ndim(); ++d) {
      got += std::to_string(arr.shape(d));
      got += (d + 1 < arr.ndim() || arr.ndim() == 1) ? "," : "";
    }
    got += ")";
    return std::string(name) + " must have shape " + expected + ", got " + got;
  };
  if (arr.ndim() != ndim) {
    throw py::value_error(describe());
  }
  py::ssize_t axis = 0;
  for (auto s : shape) {
    if (s >= 0 && arr.shape(axis) != s) {
      throw py::value_error(describe());
    }
    ++axis;
  }
}

// True when `arr` holds T in native byte order. Compared by value (kind, size, byte order),
// never by identity: an array that went through pickle carries an equal but distinct dtype.
template <typename T>
bool has_dtype(const py::array& arr) {
  const py::dtype expected = py::dtype::of<T>();
  const py::dtype got = arr.dtype();
  const char order = got.byteorder();
  const bool native = order == '=' || order == '|' || order == expected.byteorder();
  return got.kind() == expected.kind() && got.itemsize() == expected.itemsize() && native;
}

// A caller-provided output buffer, written in place: exactly dtype T, shape (rows, cols) (a
// negative size accepts any), C-contiguous and writeable. None gives a new (rows, cols) array.
template <typename T>
py::array_t<T, py::array::c_style> output_array(const py::object& out, const char* name,
                                                py::ssize_t rows, py::ssize_t cols) {
  if (out.is_none()) {
    return py::array_t<T, py::array::c_style>({rows, cols});
  }
  if (!py::isinstance<py::array>(out)) {
    throw py::type_error(std::string(name) + " must be a numpy array");
  }
  auto arr = py::reinterpret_borrow<py::array>(out);
  if (!has_dtype<T>(arr)) {
    throw py::type_error(std::string(name) + " must have dtype " +
                         std::string(py::str(py::dtype::of<T>())) + ", got " +
                         std::string(py::str(arr.dtype())));
  }
  require_shape(arr, name, {rows, cols});
  if (!(arr.flags() & py::array::c_style) || !arr.writeable()) {
    throw py::value_error(std::string(name) + " must be C-contiguous and writeable");
  }
  return py::reinterpret_borrow<py::array_t<T, py::array::c_style>>(arr);
}

}  // namespace hexguide::bindings
