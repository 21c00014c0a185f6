// reloc.Localizer: the in-process query pipeline (models/localizer.hpp) and its results.
#include <pybind11/stl.h>

#include "arrays.hpp"
#include "reloc/models/localizer.hpp"
#include "results.hpp"

namespace reloc::python {

namespace {

// reloc_localize's status rule: a solved pose is "ok", anything else "failed" (the server's
// confidence gate, "low_confidence", is the server's).
std::string status_of(const LocalizeResult& r) { return r.ok && r.solve.valid ? "ok" : "failed"; }

Array points_array(const std::vector<Eigen::Vector3f>& v) {
  return Array::of(v.empty() ? nullptr : v.front().data(), {static_cast<py::ssize_t>(v.size()), 3});
}

// The Python handle: the Localizer plus the scene a query names when it names none.
struct PyLocalizer {
  std::unique_ptr<Localizer> impl;

  std::string resolve_scene(const std::string& scene) const {
    if (!scene.empty()) {
      if (!impl->has_scene(scene)) throw py::value_error("scene '" + scene + "' is not loaded");
      return scene;
    }
    const auto all = impl->scenes();
    if (all.size() == 1) return all.front().scene;
    throw py::value_error(std::to_string(all.size()) + " scenes are loaded: name one with scene=...");
  }

  std::vector<LocalizeResult> run(const py::sequence& clouds, const std::string& scene, bool keep) const {
    const std::string name = resolve_scene(scene);
    std::vector<PointCloud> owned;
    owned.reserve(clouds.size());
    for (std::size_t i = 0; i < clouds.size(); ++i) {
      const std::string what = clouds.size() == 1 ? "points" : "points[" + std::to_string(i) + "]";
      owned.push_back(points_from_python(clouds[i], what.c_str()));
    }
    std::vector<LocalizeQuery> batch;
    for (const PointCloud& c : owned) batch.push_back({name, &c});
    py::gil_scoped_release release;  // the pipeline takes 100s of ms; let other Python threads run
    return impl->localize(batch, keep);
  }
};

}  // namespace

void bind_localizer(py::module_& m) {
  py::class_<SceneInfo>(m, "SceneInfo")
      .def_readonly("scene", &SceneInfo::scene)
      .def_readonly("version", &SceneInfo::version)
      .def_readonly("profile", &SceneInfo::profile)
      .def_readonly("global_head", &SceneInfo::global_head)
      .def_readonly("lfe", &SceneInfo::lfe)
      .def_readonly("voxel_size", &SceneInfo::voxel_size)
      .def_readonly("sc2pcr_d_thre", &SceneInfo::sc2pcr_d_thre)
      .def_readonly("sc2pcr_inlier_threshold", &SceneInfo::sc2pcr_inlier_threshold)
      .def_readonly("ransac_inlier_threshold", &SceneInfo::ransac_inlier_threshold)
      .def_readonly("scene_thresholds", &SceneInfo::scene_thresholds)
      .def_readonly("bytes", &SceneInfo::bytes)
      .def_readonly("path", &SceneInfo::path)
      .def("__repr__",
           [](const SceneInfo& s) { return "reloc.SceneInfo('" + s.scene + "', version='" + s.version + "')"; });

  py::class_<LocalizeResult> r(m, "LocalizeResult", "One in-process query's outcome.");
  r.def_readonly("ok", &LocalizeResult::ok, "False: the pipeline could not run (see error).")
      .def_readonly("error", &LocalizeResult::error)
      .def_property_readonly("status", &status_of, "'ok' (a pose was solved) or 'failed'.")
      .def_property_readonly(
          "reason", [](const LocalizeResult& x) { return x.solve.reason; },
          "Why the solver found no pose (empty when it did).")
      .def_property_readonly("timings",
                             [](const LocalizeResult& x) {
                               const PhaseTimings& t = x.timings;
                               py::dict d;
                               d["voxelize_ms"] = t.voxelize_ms, d["backbone_ms"] = t.backbone_ms,
                               d["global_ms"] = t.global_ms;
                               d["lfe_ms"] = t.lfe_ms, d["regressor_ms"] = t.regressor_ms, d["solver_ms"] = t.solver_ms;
                               d["total_ms"] = t.total_ms;
                               return d;
                             })
      .def_property_readonly(
          "corr_lidar", [](const LocalizeResult& x) { return points_array(x.corr_lidar); },
          "(K, 3) float32 LiDAR-side cell means (keep_correspondences=True).")
      .def_property_readonly(
          "corr_world", [](const LocalizeResult& x) { return points_array(x.corr_world); },
          "(K, 3) float32 predicted world points (keep_correspondences=True).")
      .def("__repr__", [](const LocalizeResult& x) {
        const Eigen::Vector3d t = x.solve.T_world_lidar.translation();
        return "reloc.LocalizeResult(status='" + status_of(x) + "', t=(" + std::to_string(t.x()) + ", " +
               std::to_string(t.y()) + ", " + std::to_string(t.z()) +
               "), inliers=" + std::to_string(x.solve.num_inliers) + "/" + std::to_string(x.num_correspondences) + ")";
      });
  def_pose_fields(r, [](const LocalizeResult& x) -> const LocalizeResult& { return x; });

  py::class_<PyLocalizer>(m, "Localizer", "The in-process pipeline: a shared backbone plus scene bundles.")
      .def(py::init([](const std::string& backbone, const std::vector<std::string>& scenes, const std::string& device,
                       int threads, const std::string& solver, int max_cells, bool override_scene_thresholds) {
             LocalizerOptions o;
             o.device = device;
             o.threads = threads;
             if (solver != "sc2pcr" && solver != "ransac")
               throw py::value_error("solver must be 'sc2pcr' or 'ransac', got '" + solver + "'");
             o.solver = solver == "ransac" ? SolverKind::kRansac : SolverKind::kSc2Pcr;
             o.max_cells = max_cells;
             o.override_scene_geometry = override_scene_thresholds;
             PyLocalizer l{Localizer::open(backbone, o)};
             for (const std::string& s : scenes) l.impl->load_scene(s);
             return l;
           }),
           py::arg("backbone"), py::arg("scenes") = std::vector<std::string>{}, py::arg("device") = "cpu",
           py::arg("threads") = 0, py::arg("solver") = "sc2pcr", py::arg("max_cells") = -1,
           py::arg("override_scene_thresholds") = false,
           "backbone: the shared backbone bundle; scenes: scene bundles to load (as reloc_localize's\n"
           "--backbone / --scene-bundle). threads: torch threads (0 = all cores).")
      .def(
          "load_scene", [](PyLocalizer& l, const std::string& path) { return l.impl->load_scene(path); },
          py::arg("path"), "Loads (or replaces) a scene bundle; returns its SceneInfo.")
      .def("has_scene", [](const PyLocalizer& l, const std::string& s) { return l.impl->has_scene(s); })
      .def("scene_info", [](const PyLocalizer& l, const std::string& s) { return l.impl->scene_info(s); })
      .def_property_readonly("scenes", [](const PyLocalizer& l) { return l.impl->scenes(); })
      .def(
          "localize",
          [](const PyLocalizer& l, const py::object& points, const std::string& scene, bool keep) {
            py::list one;
            one.append(points);
            return l.run(one, scene, keep).front();
          },
          py::arg("points"), py::kw_only(), py::arg("scene") = "", py::arg("keep_correspondences") = false,
          "Localizes one scan (LiDAR frame): a PointCloud, an (N, 3) / (N, 4) float buffer or a list of\n"
          "tuples. scene: which scene (default: the only one loaded).")
      .def("localize_batch", &PyLocalizer::run, py::arg("clouds"), py::kw_only(), py::arg("scene") = "",
           py::arg("keep_correspondences") = false, "Several scans of one scene in one backbone pass.");
}

}  // namespace reloc::python
