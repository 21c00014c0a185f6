// The dataset and point-cloud readers (reloc/io/cloud_io.hpp, reloc/io/dataset.hpp) and the pose
// metrics, as Python functions and classes. Poses come out as (M, 4, 4) float64 T_world_lidar.
#include <pybind11/stl.h>

#include "arrays.hpp"
#include "reloc/io/cloud_io.hpp"
#include "reloc/io/dataset.hpp"

namespace reloc::python {

namespace {

Array poses_array(const std::vector<Pose, Eigen::aligned_allocator<Pose>>& poses) {
  std::vector<double> v;
  v.reserve(poses.size() * 16);
  for (const Pose& T : poses) {
    const Eigen::Matrix<double, 4, 4, Eigen::RowMajor> M = T.matrix();
    v.insert(v.end(), M.data(), M.data() + 16);
  }
  return Array::of(v.data(), {static_cast<py::ssize_t>(poses.size()), 4, 4});
}

Array labels_array(const std::vector<PointLabel>& labels) {
  static_assert(sizeof(PointLabel) == 2 * sizeof(uint16_t), "PointLabel must be packed class, flags");
  return Array::of(reinterpret_cast<const uint16_t*>(labels.data()), {static_cast<py::ssize_t>(labels.size()), 2});
}

py::object json_to_python(const nlohmann::json& j) { return py::module_::import("json").attr("loads")(j.dump()); }

}  // namespace

void bind_io(py::module_& m) {
  m.def(
      "read_cloud",
      [](const std::string& path, const std::string& format) {
        return format.empty() ? read_cloud(path) : read_cloud(path, parse_cloud_format(format));
      },
      py::arg("path"), py::arg("format") = "",
      "A scan file as a PointCloud. format: kitti (bin), nclt, oxford, pcd, ply; empty = by extension.");
  m.def(
      "write_kitti_bin",
      [](const std::string& path, const py::object& points) { write_kitti_bin(path, points_from_python(points)); },
      py::arg("path"), py::arg("points"));
  m.def(
      "write_pcd",
      [](const std::string& path, const py::object& points, bool binary) {
        write_pcd(path, points_from_python(points), binary);
      },
      py::arg("path"), py::arg("points"), py::arg("binary") = true);
  m.def(
      "write_ply",
      [](const std::string& path, const py::object& points) { write_ply(path, points_from_python(points)); },
      py::arg("path"), py::arg("points"));
  m.def(
      "read_labels", [](const std::string& path) { return labels_array(read_labels(path)); }, py::arg("path"),
      "Simulator labels as an (N, 2) uint16 Array: class id, flags (bit 0 = dynamic).");
  m.def(
      "read_kitti_poses", [](const std::string& path) { return poses_array(read_kitti_poses(path)); }, py::arg("path"),
      "KITTI poses.txt as an (M, 4, 4) float64 Array of T_world_lidar.");
  m.def("read_times", &read_times, py::arg("path"));

  m.def(
      "translation_error",
      [](const py::object& T_gt, const py::object& T_est) {
        return translation_error(pose_from_python(T_gt, "T_gt"), pose_from_python(T_est, "T_est"));
      },
      py::arg("T_gt"), py::arg("T_est"), "Translation error (m) between two 4x4 poses.");
  m.def(
      "rotation_error_deg",
      [](const py::object& T_gt, const py::object& T_est) {
        return rotation_error_deg(pose_from_python(T_gt, "T_gt"), pose_from_python(T_est, "T_est"));
      },
      py::arg("T_gt"), py::arg("T_est"), "Rotation error (degrees) between two 4x4 poses.");

  py::class_<Sequence>(m, "Sequence", "Scans with their ground-truth T_world_lidar and times.")
      .def_readonly("name", &Sequence::name)
      .def_readonly("role", &Sequence::role)
      .def_readonly("scan_paths", &Sequence::scan_paths)
      .def_readonly("label_paths", &Sequence::label_paths)
      .def_readonly("times", &Sequence::times)
      .def("__len__", &Sequence::size)
      .def("scan", &Sequence::scan, py::arg("index"), "Reads scan `index` (PointCloud, LiDAR frame).")
      .def(
          "labels", [](const Sequence& s, std::size_t i) { return labels_array(read_labels(s.label_paths.at(i))); },
          py::arg("index"))
      .def_property_readonly(
          "T_world_lidar", [](const Sequence& s) { return poses_array(s.T_world_lidar); },
          "(M, 4, 4) float64: world <- lidar for every scan.")
      .def(
          "pose", [](const Sequence& s, std::size_t i) { return pose_array(s.T_world_lidar.at(i)); }, py::arg("index"),
          "(4, 4) float64 T_world_lidar of scan `index`.")
      .def("__repr__", [](const Sequence& s) {
        return "reloc.Sequence('" + s.name + "', role='" + s.role + "', " + std::to_string(s.size()) + " scans)";
      });

  py::class_<Dataset>(m, "Dataset", "A native dataset (ROOT/dataset.json + sequences).")
      .def_readonly("root", &Dataset::root)
      .def_readonly("name", &Dataset::name)
      .def_readonly("sequences", &Dataset::sequences)
      .def_property_readonly("manifest", [](const Dataset& d) { return json_to_python(d.manifest); })
      .def("sequence", &Dataset::sequence, py::arg("name"), py::return_value_policy::copy)
      .def(
          "with_role",
          [](const Dataset& d, const std::string& role) {
            std::vector<Sequence> out;
            for (const Sequence* s : d.with_role(role)) out.push_back(*s);
            return out;
          },
          py::arg("role"), "The sequences with role 'train' or 'test'.")
      .def("__repr__", [](const Dataset& d) {
        return "reloc.Dataset('" + d.name + "', " + std::to_string(d.sequences.size()) + " sequences)";
      });

  m.def("load_dataset", &load_dataset, py::arg("root"));
  m.def("load_native_sequence", &load_native_sequence, py::arg("dir"), py::arg("name"), py::arg("role") = "test");
  m.def("load_nclt_sequence", &load_nclt_sequence, py::arg("dir"), py::arg("groundtruth_csv"), py::arg("role") = "test",
        py::arg("max_dt_s") = 0.1);
  m.def("load_oxford_sequence", &load_oxford_sequence, py::arg("dir"), py::arg("pose_csv"), py::arg("role") = "test",
        py::arg("max_dt_s") = 0.1);
}

}  // namespace reloc::python
