#pragma once
// Buffers in and out of the extension without numpy: `Array` is a small owned n-d array that
// exposes the buffer protocol (memoryview, numpy.asarray, array.array all read it), and
// `points_from_python` turns any (N, 3) / (N, 4) float buffer, or a list of tuples, into a
// reloc::PointCloud.
#include <pybind11/pybind11.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "reloc/core/geometry.hpp"
#include "reloc/core/point_cloud.hpp"

namespace reloc::python {

namespace py = pybind11;

// Row-major, owned bytes plus the struct-module format of one item ("f", "d", "i", "H").
struct Array {
  std::vector<unsigned char> bytes;
  std::string format;
  py::ssize_t itemsize = 0;
  std::vector<py::ssize_t> shape;

  template <class T>
  static Array of(const T* data, std::vector<py::ssize_t> shape) {
    Array a;
    a.format = py::format_descriptor<T>::format();
    a.itemsize = sizeof(T);
    a.shape = std::move(shape);
    std::size_t n = 1;
    for (py::ssize_t s : a.shape) n *= static_cast<std::size_t>(s);
    a.bytes.resize(n * sizeof(T));
    if (n > 0) std::memcpy(a.bytes.data(), data, n * sizeof(T));
    return a;
  }
  py::buffer_info info() {
    std::vector<py::ssize_t> strides(shape.size());
    py::ssize_t step = itemsize;
    for (std::size_t k = shape.size(); k-- > 0;) {
      strides[k] = step;
      step *= shape[k];
    }
    return py::buffer_info(bytes.data(), itemsize, format, static_cast<py::ssize_t>(shape.size()), shape, strides);
  }
};

// Registers reloc.Array and reloc.PointCloud.
void bind_buffers(py::module_& m);

// Points in the LiDAR frame from a reloc.PointCloud, a buffer of float32 / float64 with shape
// (N, 3) = x, y, z or (N, 4) = x, y, z, intensity (any strides), or a sequence of 3- or 4-tuples.
// Throws py::value_error / py::type_error naming `what` and the problem (dtype, shape, empty).
PointCloud points_from_python(const py::handle& obj, const char* what = "points");

// A pose as a (4, 4) float64 row-major Array, and back from any (4, 4) float buffer or nested list
// (the last row must be 0 0 0 1; the rotation is used as given).
Array pose_array(const Pose& T);
Pose pose_from_python(const py::handle& obj, const char* what = "pose");
// A (6, 6) covariance from any float buffer or nested list: finite and symmetric.
Eigen::Matrix<double, 6, 6> covariance_from_python(const py::handle& obj, const char* what = "covariance");

}  // namespace reloc::python
