#pragma once
// The pose fields of a reloc::LocalizeResult, defined once for every Python class that carries one
// (reloc.LocalizeResult itself and reloc.ClientResult, which forwards to its .result).
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "arrays.hpp"
#include "reloc/models/localizer.hpp"

namespace reloc::python {

// get(const C&) -> const LocalizeResult&.
template <class Class, class Get>
void def_pose_fields(Class& cls, Get get) {
  using C = typename Class::type;
  cls.def_property_readonly(
         "T_world_lidar", [get](const C& c) { return pose_array(get(c).solve.T_world_lidar); },
         "(4, 4) float64 world <- lidar (identity when no pose was solved).")
      .def_property_readonly(
          "translation",
          [get](const C& c) {
            const Eigen::Vector3d t = get(c).solve.T_world_lidar.translation();
            return py::make_tuple(t.x(), t.y(), t.z());
          },
          "(x, y, z) of the LiDAR in the world frame (m).")
      .def_property_readonly(
          "quaternion_xyzw",
          [get](const C& c) {
            const Eigen::Quaterniond q(get(c).solve.T_world_lidar.linear());
            return py::make_tuple(q.x(), q.y(), q.z(), q.w());
          },
          "Rotation world <- lidar as (qx, qy, qz, qw), the results CSV's order.")
      .def_property_readonly("pose_valid", [get](const C& c) { return get(c).solve.valid; })
      .def_property_readonly("num_inliers", [get](const C& c) { return get(c).solve.num_inliers; })
      .def_property_readonly(
          "inliers",
          [get](const C& c) {
            const std::vector<int>& v = get(c).solve.inliers;
            return Array::of(v.data(), {static_cast<py::ssize_t>(v.size())});
          },
          "int32 indices of the inlier correspondences.")
      .def_property_readonly("num_correspondences", [get](const C& c) { return get(c).num_correspondences; })
      .def_property_readonly("inlier_ratio", [get](const C& c) { return get(c).solve.inlier_ratio; })
      .def_property_readonly("mean_residual", [get](const C& c) { return get(c).solve.mean_residual; })
      .def_property_readonly(
          "covariance",
          [get](const C& c) {
            const Eigen::Matrix<double, 6, 6, Eigen::RowMajor> S = get(c).solve.covariance;
            return Array::of(S.data(), {6, 6});
          },
          "(6, 6) float64 pose covariance, [rotation; translation] in the LiDAR frame (solver.hpp).")
      .def_property_readonly("num_points", [get](const C& c) { return get(c).num_points; })
      .def_property_readonly("num_voxels", [get](const C& c) { return get(c).num_voxels; })
      .def_property_readonly("voxel_size", [get](const C& c) { return get(c).voxel_size; })
      .def_property_readonly("scene", [get](const C& c) { return get(c).scene; })
      .def_property_readonly("model_version", [get](const C& c) { return get(c).model_version; });
}

}  // namespace reloc::python
