#pragma once
// The query pipeline, usable without DDS (server, eval, bench):
// scan -> voxelize -> backbone -> global head -> LFE -> regressor -> correspondences -> solver.
// No torch headers here: the implementation is behind a pimpl so services compile fast.
#include <memory>
#include <string>
#include <vector>

#include "reloc/core/localize_result.hpp"
#include "reloc/core/point_cloud.hpp"
#include "reloc/core/solver.hpp"

namespace reloc {

enum class SolverKind { kSc2Pcr, kRansac };

struct LocalizerOptions {
  std::string device = "cpu";  // "cpu" or "cuda"
  int threads = 0;  // torch intra-op threads; 0 = all cores
  SolverKind solver = SolverKind::kSc2Pcr;
  // Scene geometry rule. Each query is voxelized at its scene's voxel size (the scene model was
  // trained at it, so it is never overridden; a manifest without one: the backbone's). The solver
  // thresholds (sc2pcr.d_thre, sc2pcr.inlier_threshold, ransac.inlier_threshold) come from the
  // scene manifest where it has them and from sc2pcr / ransac below where it does not (older
  // bundles and fixed-geometry training: the behaviour before scenes carried thresholds).
  // override_scene_geometry = true: the thresholds below apply to every scene. Every other solver
  // setting always comes from here.
  Sc2PcrParams sc2pcr;
  RansacParams ransac;
  bool override_scene_geometry = false;
  // Stride-8 cells per scan through the LFE and regressor (= correspondences), evenly spread;
  // -1 = the backbone profile's max_cells, 0 = all.
  int max_cells = -1;
};

struct SceneInfo {
  std::string scene;
  std::string version;
  std::string profile;
  std::string global_head;  // "reloc" or "lightloc"
  bool lfe = true;
  float voxel_size = 0.25f;  // the scene's: what its queries are voxelized at (m)
  // The thresholds its queries' solver uses (m), after the rule in LocalizerOptions, and whether
  // they came from the scene manifest.
  double sc2pcr_d_thre = 0, sc2pcr_inlier_threshold = 0, ransac_inlier_threshold = 0;
  bool scene_thresholds = false;
  std::size_t bytes = 0;  // bundle size on disk
  std::string path;
};

struct LocalizeQuery {
  std::string scene;
  const PointCloud* cloud = nullptr;  // LiDAR frame, raw or already voxelized
  // A robot's predicted pose (its track, issue #16): the solver uses only the correspondences it
  // explains (none: all, as a single-scan query). Borrowed for the call.
  const PosePrior* prior = nullptr;
};

class Localizer {
 public:
  // Loads the shared backbone bundle; throws BundleError (see bundle.hpp) with a precise message.
  static std::unique_ptr<Localizer> open(const std::string& backbone_path, const LocalizerOptions& options = {});
  virtual ~Localizer() = default;
  // Loads (or atomically replaces) a scene bundle; returns its info. On failure throws and the
  // previously loaded version of that scene keeps serving.
  virtual SceneInfo load_scene(const std::string& scene_bundle_path) = 0;
  virtual bool has_scene(const std::string& scene) const = 0;
  virtual SceneInfo scene_info(const std::string& scene) const = 0;  // throws std::out_of_range
  virtual std::vector<SceneInfo> scenes() const = 0;
  // Thread-safe. Queries of different scenes share one backbone pass, also when the scenes'
  // voxel sizes differ (the backbone works on integer voxel coordinates).
  virtual std::vector<LocalizeResult> localize(const std::vector<LocalizeQuery>& batch,
                                               bool keep_correspondences = false) const = 0;
  virtual std::size_t backbone_bytes() const = 0;
};

}  // namespace reloc
