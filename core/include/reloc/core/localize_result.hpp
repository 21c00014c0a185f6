#pragma once
// What one localization query returns, torch-free and DDS-free: the Localizer (models/) fills it,
// the wire conversions (dds/) and the client map it to and from PoseReply.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "reloc/core/solver.hpp"

namespace reloc {

struct PhaseTimings {
  double voxelize_ms = 0, backbone_ms = 0, global_ms = 0, lfe_ms = 0, regressor_ms = 0, solver_ms = 0, total_ms = 0;
};

// What became of one query: callers map it to their own statuses instead of guessing from counts.
enum class LocalizeStatus {
  kOk,  // the solver found a pose (its confidence is the caller's policy)
  kNoPose,  // the pipeline ran, the solver found no pose (see error)
  kBadInput,  // the scan cannot be localized (no cloud, too few voxels)
  kUnknownScene,  // no scene of that name is loaded
  kInternal,  // the pipeline failed (backbone, scene model, inconsistent shapes): not the scan's fault
};
const char* localize_status_name(LocalizeStatus status);

struct LocalizeResult {
  LocalizeStatus status = LocalizeStatus::kInternal;  // set on every path; the default is never a success
  bool ok = false;  // status == kOk; false: see error
  std::string error;
  SolverResult solve;  // pose, inliers, covariance
  int num_points = 0, num_voxels = 0, num_correspondences = 0;
  // Correspondences a query's prior kept for the solver (its solve.* counts are over these);
  // -1: no prior, or one too few pairs agreed with, so all went to the solver.
  int num_prior_kept = -1;
  float voxel_size = 0;  // what the scan was voxelized at: its scene's (0 = unknown scene)
  PhaseTimings timings;
  std::string scene, model_version;
  // Per correspondence (stride-8 cell): LiDAR-side mean point and predicted world point; kept for
  // evaluation (per-class errors) when LocalizeOptions.keep_correspondences is set.
  std::vector<Eigen::Vector3f> corr_lidar, corr_world;
};

}  // namespace reloc
