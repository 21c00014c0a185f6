// reloc.Client: the DDS localization client (client/client.hpp). Calls block until the reply (or
// the client's timeout) with the GIL released.
#include <pybind11/stl.h>

#include "arrays.hpp"
#include "reloc/client/client.hpp"
#include "reloc/dds/motion.hpp"
#include "results.hpp"

namespace reloc::python {

void bind_client(py::module_& m) {
  using client::Client;
  using client::ClientOptions;
  using client::ClientResult;
  using client::SceneDeclaration;
  py::register_exception<dds::DdsError>(m, "DdsError", PyExc_RuntimeError);

  py::class_<SceneDeclaration>(m, "SceneDeclaration", "A scene as a server's heartbeat declares it.")
      .def_readonly("scene", &SceneDeclaration::scene)
      .def_readonly("version", &SceneDeclaration::version)
      .def_readonly("server_id", &SceneDeclaration::server_id)
      .def_readonly("voxel_size", &SceneDeclaration::voxel_size)
      .def_readonly("max_points", &SceneDeclaration::max_points);

  py::class_<ClientResult> r(m, "ClientResult", "A server's reply (or a timeout) to one request.");
  r.def_readonly("status", &ClientResult::status,
                 "The reply status: 'ok', 'low_confidence', 'bad_input', ..., or 'timeout' / 'send_failed'.")
      .def_readonly("replied", &ClientResult::replied)
      .def_property_readonly("ok", &ClientResult::ok, "Replied with status ok.")
      .def_readonly("message", &ClientResult::message)
      .def_readonly("request_id", &ClientResult::request_id)
      .def_readonly("server_id", &ClientResult::server_id)
      .def_readonly("latency_ms", &ClientResult::latency_ms)
      .def_readonly("attempts", &ClientResult::attempts)
      .def_readonly("result", &ClientResult::result, "The LocalizeResult the server sent back.")
      .def("__repr__", [](const ClientResult& x) {
        return "reloc.ClientResult(status='" + x.status + "', server='" + x.server_id +
               "', inliers=" + std::to_string(x.result.solve.num_inliers) + ")";
      });
  def_pose_fields(r, [](const ClientResult& x) -> const LocalizeResult& { return x.result; });
  // The server's track of a tracked request (issue #16); None when the request was not tracked.
  r.def_property_readonly(
       "track_state",
       [](const ClientResult& x) -> py::object {
         if (!x.track) return py::none();
         return py::str(dds::track_status_name(x.track->state()));
       },
       "'global', 'tracking', 'lost', 'none' or 'bad_hint'; None for an untracked request.")
      .def_property_readonly(
          "track_T_world_lidar",
          [](const ClientResult& x) -> py::object {
            if (!x.track) return py::none();
            return py::cast(pose_array(dds::track_reply_pose(*x.track).T_world_lidar));
          },
          "(4, 4) float64 fused pose world <- lidar; None for an untracked request.")
      .def_property_readonly(
          "track_covariance",
          [](const ClientResult& x) -> py::object {
            if (!x.track) return py::none();
            const Eigen::Matrix<double, 6, 6, Eigen::RowMajor> S = dds::track_reply_pose(*x.track).covariance;
            return py::cast(Array::of(S.data(), {6, 6}));
          },
          "(6, 6) float64 covariance of the fused pose; None for an untracked request.")
      .def_property_readonly(
          "track_scan_used",
          [](const ClientResult& x) -> py::object {
            if (!x.track) return py::none();
            return py::bool_(x.track->scan_used());
          },
          "Whether the scan's pose was fused into the track; None for an untracked request.");

  py::class_<Client>(m, "Client", "Localizes scans through reloc_server over DDS.")
      .def(py::init([](int domain, const std::string& robot_id, double timeout_s, double retry_interval_s,
                       int max_retries, double server_timeout_s, const std::string& dds_profile,
                       const std::string& dds_profiles_file) {
             ClientOptions o;
             o.dds.domain = domain;
             o.dds.profile = dds_profile;
             o.dds.profiles_file = dds_profiles_file;
             o.robot_id = robot_id;
             o.timeout_s = timeout_s;
             o.retry_interval_s = retry_interval_s;
             o.max_retries = max_retries;
             o.server_timeout_s = server_timeout_s;
             return std::make_unique<Client>(std::move(o));
           }),
           py::arg("domain") = 0, py::arg("robot_id") = "robot", py::arg("timeout_s") = 10.0,
           py::arg("retry_interval_s") = 2.0, py::arg("max_retries") = 3, py::arg("server_timeout_s") = 3.0,
           py::arg("dds_profile") = "", py::arg("dds_profiles_file") = "",
           "dds_profile: 'shm' | 'udp' (empty: $RELOC_DDS_PROFILE, else shm).")
      .def("wait_for_scene", &Client::wait_for_scene, py::arg("scene"), py::arg("timeout_s"),
           py::call_guard<py::gil_scoped_release>(), "The scene's declaration once a server lists it; None on timeout.")
      .def("wait_for_server", &Client::wait_for_server, py::arg("timeout_s"), py::call_guard<py::gil_scoped_release>())
      .def_property_readonly("robot_id", &Client::robot_id)
      .def(
          "localize",
          [](Client& c, const py::object& points, const std::string& scene, bool raw, float voxel_size,
             bool with_intensity, double stamp, const std::string& frame_id, bool track, const py::object& motion,
             const py::object& motion_covariance, const py::object& initial_pose,
             const py::object& initial_covariance) {
            const PointCloud cloud = points_from_python(points);
            client::ScanOptions o;
            o.track = track;
            if (!motion.is_none()) {
              if (motion_covariance.is_none()) throw py::value_error("motion: needs motion_covariance");
              o.motion = OdometryStep{pose_from_python(motion, "motion"),
                                      covariance_from_python(motion_covariance, "motion_covariance")};
            }
            if (!initial_pose.is_none()) {
              if (initial_covariance.is_none()) throw py::value_error("initial_pose: needs initial_covariance");
              o.initial_pose = ScanPose{pose_from_python(initial_pose, "initial_pose"),
                                        covariance_from_python(initial_covariance, "initial_covariance")};
            }
            o.raw = raw;
            o.voxel_size = voxel_size;
            o.with_intensity = with_intensity;
            o.stamp = stamp;
            o.frame_id = frame_id;
            py::gil_scoped_release release;
            return c.localize(cloud, scene, o).get();
          },
          py::arg("points"), py::kw_only(), py::arg("scene"), py::arg("raw") = false, py::arg("voxel_size") = 0.f,
          py::arg("with_intensity") = false, py::arg("stamp") = 0.0, py::arg("frame_id") = "lidar",
          py::arg("track") = false, py::arg("motion") = py::none(), py::arg("motion_covariance") = py::none(),
          py::arg("initial_pose") = py::none(), py::arg("initial_covariance") = py::none(),
          "Sends one scan (voxelized at the scene's declared voxel size unless raw) and waits for the reply. "
          "Tracked (track=True, or a motion or initial pose given): a (4, 4) motion T_prev_curr since this "
          "client's previous tracked request with its (6, 6) covariance [rot; trans], and/or the robot's own "
          "(4, 4) T_world_lidar estimate; the result then carries the server's track (track_state, ...).");
}

}  // namespace reloc::python
