// The extension module reloc._reloc; python/reloc/__init__.py re-exports it as `reloc`.
#include <pybind11/pybind11.h>

#include "arrays.hpp"
#include "reloc/io/io_error.hpp"
#include "reloc/models/bundle.hpp"

namespace reloc::python {
void bind_io(py::module_& m);
void bind_localizer(py::module_& m);
#ifdef RELOC_PYTHON_WITH_CLIENT
void bind_client(py::module_& m);
#endif
}  // namespace reloc::python

PYBIND11_MODULE(_reloc, m) {
  namespace py = pybind11;
  using namespace reloc::python;
  m.doc() = "ReLoc: map-free LiDAR localization (in-process Localizer, dataset readers, DDS client)";
  // C++ errors keep their message; the other std exceptions map as pybind11 does (invalid_argument ->
  // ValueError, out_of_range -> IndexError, runtime_error -> RuntimeError).
  py::register_exception<reloc::IoError>(m, "IoError", PyExc_OSError);
  py::register_exception<reloc::BundleError>(m, "BundleError", PyExc_RuntimeError);
  bind_buffers(m);
  bind_io(m);
  bind_localizer(m);
#ifdef RELOC_PYTHON_WITH_CLIENT
  bind_client(m);
  m.attr("has_client") = true;
#else
  m.attr("has_client") = false;
#endif
}
