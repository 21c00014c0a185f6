#pragma once
// A scene's voxel size and solver thresholds (JobConfig::scene_geometry). "fixed": the job's
// voxel_size and the Localizer's thresholds, as for every scene before. "auto": chosen from the
// training scans by choose_scene_geometry, so a hand-held solid-state sensor in a 15 m room and a
// car-mounted spinning LiDAR on a street both get enough stride-8 cells of a sensible size.
// Torch-free.
#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "data.hpp"

namespace reloc::trainer {

// The knobs of the auto rule (see choose_scene_geometry).
struct SceneGeometryRule {
  double min_voxel = 0.05, max_voxel = 0.5;  // clamp (m)
  double far_range_cells = 10;  // the scan's 90th-percentile range spans this many cells
  double extent_cells = 16;  // at least this many cells across the mapped area
  int target_cells = 1000;  // stride-8 cells a typical scan should give ...
  double points_per_cell = 5;  // ... as far as its points allow at this many points per cell
  int max_scans = 16;  // scans sampled (evenly spread) for the statistics
};

struct SceneGeometry {
  std::string mode = "fixed";  // "fixed" | "auto"
  float voxel_size = 0.25f;  // m
  double cell_size = 2.0;  // stride-8 cell = 8 x voxel_size (m)
  // Solver thresholds for the scene manifest (m); 0 = not written: the Localizer's options apply.
  double sc2pcr_d_thre = 0, sc2pcr_inlier_threshold = 0, ransac_inlier_threshold = 0;
  // What the auto choice saw (medians over the sampled scans) and which term set the size:
  // "far_range", "extent", "cells", clamped to "min_voxel" / "max_voxel".
  int scans = 0;
  double median_points = 0, median_range = 0, p90_range = 0, trajectory_extent = 0, scene_extent = 0;
  double median_cells = 0;  // stride-8 cells per scan at the chosen voxel size
  std::string limited_by;
  nlohmann::json to_json() const;  // recorded in the scene manifest's training summary
};

// Stride-8 cells the Localizer makes of a scan at `voxel` (voxelize + pool_to_stride).
int stride8_cells(const std::vector<Eigen::Vector3f>& scan, float voxel);

// The auto rule, on LiDAR-frame scans (sensor at the origin) and the world positions of the
// training scans (trajectory):
//   r90    = median over scans of the 90th-percentile point range |p|
//   extent = larger horizontal side of the trajectory's bounding box + 2 r90 (the mapped area)
//   v      = min(r90 / (8 far_range_cells), extent / (8 extent_cells))
//            (KITTI HDL-64 street scans: r90 = 19 m -> 0.235 m, about today's fixed 0.25 m; a
//            hand-held 70 deg sensor in a 15 m room: r90 = 9 m -> 0.115 m, then shrunk for cells)
//   then, while the median scan gives fewer than min(target_cells, median points / points_per_cell)
//   stride-8 cells, v shrinks by 20 % (down to min_voxel);
//   v      = clamp(v, min_voxel, max_voxel), rounded to 5 mm.
// Thresholds follow the cell: SC2-PCR d_thre = inlier_threshold = RANSAC inlier_threshold = 8 v
// (2 m = 8 x 0.25 m today). Throws std::invalid_argument when no scan has a finite point.
SceneGeometry choose_scene_geometry(const std::vector<std::vector<Eigen::Vector3f>>& scans,
                                    const std::vector<Eigen::Vector3d>& positions, const SceneGeometryRule& rule = {});

// The job's geometry for `set`: fixed -> c.voxel_size, no thresholds; auto -> choose_scene_geometry
// on up to rule.max_scans evenly spread training scans and all training positions.
SceneGeometry scene_geometry_for(const JobConfig& c, const TrainSet& set, const SceneGeometryRule& rule = {});

}  // namespace reloc::trainer
