// reloc.Array (owned n-d buffer) and reloc.PointCloud (a scan, its xyz exposed without a copy),
// and the conversion of Python points into a reloc::PointCloud.
#include "arrays.hpp"

#include <pybind11/stl.h>

#include <algorithm>
#include <string>

namespace reloc::python {

namespace {

static_assert(sizeof(Eigen::Vector3f) == 3 * sizeof(float), "PointCloud::xyz must be packed x, y, z");

// The element type of a buffer format: 'f', 'd' or 0 for anything else. Byte-order prefixes are
// fine when they mean this machine's order.
char float_kind(const std::string& format) {
  std::string f = format;
  const bool little = __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__;
  const bool native = !f.empty() && (f[0] == '@' || f[0] == '=' || (f[0] == '<' && little) ||
                                     ((f[0] == '>' || f[0] == '!') && !little));
  if (native) f.erase(0, 1);
  return f == "f" || f == "d" ? f[0] : 0;
}

PointCloud from_buffer(const py::buffer& b, const char* what) {
  const py::buffer_info info = b.request();
  const char kind = float_kind(info.format);
  if (!kind)
    throw py::type_error(std::string(what) + ": expected float32 or float64 values, got buffer format '" + info.format +
                         "'");
  if (info.ndim != 2 || (info.shape[1] != 3 && info.shape[1] != 4)) {
    std::string shape;
    for (py::ssize_t s : info.shape) shape += (shape.empty() ? "" : ", ") + std::to_string(s);
    throw py::value_error(std::string(what) + ": expected shape (N, 3) or (N, 4), got (" + shape + ")");
  }
  const py::ssize_t n = info.shape[0], cols = info.shape[1];
  if (n == 0) throw py::value_error(std::string(what) + ": no points");
  const auto* base = static_cast<const unsigned char*>(info.ptr);
  auto at = [&](py::ssize_t i, py::ssize_t j) {
    const unsigned char* p = base + i * info.strides[0] + j * info.strides[1];
    if (kind == 'f') {
      float v;
      std::memcpy(&v, p, sizeof v);
      return v;
    }
    double v;
    std::memcpy(&v, p, sizeof v);
    return static_cast<float>(v);
  };
  PointCloud c;
  c.reserve(static_cast<std::size_t>(n));
  for (py::ssize_t i = 0; i < n; ++i)
    c.push_back(Eigen::Vector3f(at(i, 0), at(i, 1), at(i, 2)), cols == 4 ? at(i, 3) : 0.f);
  if (cols == 3) c.intensity.clear();  // the source had none
  return c;
}

PointCloud from_sequence(const py::sequence& rows, const char* what) {
  if (rows.size() == 0) throw py::value_error(std::string(what) + ": no points");
  PointCloud c;
  c.reserve(rows.size());
  std::size_t cols = 0;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const py::object row = rows[i];
    if (!py::isinstance<py::sequence>(row) || py::isinstance<py::str>(row))
      throw py::type_error(std::string(what) + ": row " + std::to_string(i) + " is not a sequence of numbers");
    const auto r = row.cast<py::sequence>();
    if (i == 0) cols = r.size();
    if ((r.size() != 3 && r.size() != 4) || r.size() != cols)
      throw py::value_error(std::string(what) + ": row " + std::to_string(i) + " has " + std::to_string(r.size()) +
                            " values (expected " + (i == 0 ? std::string("3 or 4") : std::to_string(cols)) + ")");
    float v[4] = {0, 0, 0, 0};
    try {
      for (std::size_t j = 0; j < cols; ++j) v[j] = r[j].cast<float>();
    } catch (const py::cast_error&) {
      throw py::type_error(std::string(what) + ": row " + std::to_string(i) + " holds a value that is not a number");
    }
    c.push_back(Eigen::Vector3f(v[0], v[1], v[2]), v[3]);
  }
  if (cols == 3) c.intensity.clear();
  return c;
}

}  // namespace

PointCloud points_from_python(const py::handle& obj, const char* what) {
  if (py::isinstance<PointCloud>(obj)) {
    const auto& c = obj.cast<const PointCloud&>();
    if (c.empty()) throw py::value_error(std::string(what) + ": no points");
    return c;
  }
  if (PyObject_CheckBuffer(obj.ptr())) return from_buffer(py::reinterpret_borrow<py::buffer>(obj), what);
  if (py::isinstance<py::sequence>(obj) && !py::isinstance<py::str>(obj))
    return from_sequence(py::reinterpret_borrow<py::sequence>(obj), what);
  throw py::type_error(std::string(what) +
                       ": expected a buffer of shape (N, 3) or (N, 4), a list of (x, y, z[, i]) "
                       "tuples or a reloc.PointCloud, got " +
                       std::string(py::str(obj.get_type())));
}

Array pose_array(const Pose& T) {
  const Eigen::Matrix<double, 4, 4, Eigen::RowMajor> M = T.matrix();
  return Array::of(M.data(), {4, 4});
}

namespace {
// An n x n matrix through tolist(): buffers (numpy, reloc.Array, any dtype) and nested lists alike.
template <int N>
Eigen::Matrix<double, N, N> square_from_python(const py::handle& obj, const char* what) {
  const auto o = py::reinterpret_borrow<py::object>(obj);
  const py::object rows = PyObject_CheckBuffer(obj.ptr()) ? py::memoryview(o).attr("tolist")() : o;
  Eigen::Matrix<double, N, N> M;
  try {
    const auto r = rows.cast<std::vector<std::vector<double>>>();
    if (r.size() != N) throw py::cast_error();
    for (int i = 0; i < N; ++i) {
      if (r[i].size() != N) throw py::cast_error();
      for (int j = 0; j < N; ++j) M(i, j) = r[i][j];
    }
  } catch (const py::cast_error&) {
    throw py::value_error(std::string(what) + ": expected a " + std::to_string(N) + "x" + std::to_string(N) +
                          " matrix of numbers");
  }
  return M;
}
}  // namespace

Eigen::Matrix<double, 6, 6> covariance_from_python(const py::handle& obj, const char* what) {
  const Eigen::Matrix<double, 6, 6> S = square_from_python<6>(obj, what);
  if (!S.allFinite() || !(S - S.transpose()).isZero(1e-12 * std::max(1.0, S.cwiseAbs().maxCoeff())))
    throw py::value_error(std::string(what) + ": expected a finite symmetric matrix");
  return S;
}

Pose pose_from_python(const py::handle& obj, const char* what) {
  const Eigen::Matrix4d M = square_from_python<4>(obj, what);
  if (!M.allFinite() || (M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9)
    throw py::value_error(std::string(what) + ": expected finite values and a last row of 0 0 0 1");
  Pose T = Pose::Identity();
  T.matrix() = M;
  return T;
}

void bind_buffers(py::module_& m) {
  py::class_<Array>(m, "Array", py::buffer_protocol(),
                    "An owned n-d array with the buffer protocol: memoryview(a), numpy.asarray(a).")
      .def_buffer([](Array& a) { return a.info(); })
      .def_property_readonly("shape", [](const Array& a) { return py::tuple(py::cast(a.shape)); })
      .def_property_readonly("format", [](const Array& a) { return a.format; })
      .def("__len__", [](const Array& a) { return a.shape.empty() ? py::ssize_t(0) : a.shape[0]; })
      .def(
          "tolist", [](py::object self) { return py::memoryview(self).attr("tolist")(); },
          "Nested Python lists (no numpy needed).")
      .def("__repr__", [](const Array& a) {
        std::string s;
        for (py::ssize_t d : a.shape) s += (s.empty() ? "" : ", ") + std::to_string(d);
        return "reloc.Array(shape=(" + s + "), format='" + a.format + "')";
      });

  py::class_<PointCloud>(m, "PointCloud", py::buffer_protocol(),
                         "A scan in the LiDAR frame. Its buffer is the (N, 3) float32 xyz, without a copy.")
      .def(py::init([](const py::object& points) { return points_from_python(points); }), py::arg("points"),
           "From a float32/float64 buffer of shape (N, 3) or (N, 4) (x, y, z[, intensity]) or a list of tuples.")
      .def_buffer([](PointCloud& c) {
        return py::buffer_info(c.xyz.data(), sizeof(float), py::format_descriptor<float>::format(), 2,
                               {static_cast<py::ssize_t>(c.size()), py::ssize_t(3)},
                               {static_cast<py::ssize_t>(3 * sizeof(float)), static_cast<py::ssize_t>(sizeof(float))});
      })
      .def("__len__", &PointCloud::size)
      .def_property_readonly("has_intensity", [](const PointCloud& c) { return !c.intensity.empty(); })
      .def_property_readonly(
          "intensity",
          [](const PointCloud& c) {
            return Array::of(c.intensity.data(), {static_cast<py::ssize_t>(c.intensity.size())});
          },
          "(N,) float32, or (0,) when the source had none.")
      .def(
          "xyzi",
          [](const PointCloud& c) {
            std::vector<float> v(4 * c.size(), 0.f);
            for (std::size_t i = 0; i < c.size(); ++i) {
              for (int k = 0; k < 3; ++k) v[4 * i + k] = c.xyz[i][k];
              if (!c.intensity.empty()) v[4 * i + 3] = c.intensity[i];
            }
            return Array::of(v.data(), {static_cast<py::ssize_t>(c.size()), py::ssize_t(4)});
          },
          "(N, 4) float32 copy: x, y, z, intensity (0 where the source had none).")
      .def("__repr__", [](const PointCloud& c) {
        return "reloc.PointCloud(" + std::to_string(c.size()) + " points" + (c.intensity.empty() ? "" : ", intensity") +
               ")";
      });
}

}  // namespace reloc::python
