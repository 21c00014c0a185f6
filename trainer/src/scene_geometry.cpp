#include "scene_geometry.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "reloc/core/voxelize.hpp"

namespace reloc::trainer {

namespace {

constexpr int kStride = 8;  // the backbone's output stride: one correspondence per stride-8 cell

// q-quantile (0..1) by partial sort; v is taken by value (reordered).
double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// From the rounded voxel in double (not the float), so a 0.335 m voxel gives 2.68 m, not 2.6800001.
void set_thresholds(SceneGeometry& g, double voxel) {
  g.voxel_size = static_cast<float>(voxel);
  g.cell_size = kStride * voxel;
  g.sc2pcr_d_thre = g.sc2pcr_inlier_threshold = g.ransac_inlier_threshold = g.cell_size;
}

}  // namespace

nlohmann::json SceneGeometry::to_json() const {
  nlohmann::json j{{"mode", mode}, {"voxel_size", voxel_size}, {"cell_size", cell_size}};
  if (mode == "auto")
    j.update({{"sc2pcr_d_thre", sc2pcr_d_thre},
              {"sc2pcr_inlier_threshold", sc2pcr_inlier_threshold},
              {"ransac_inlier_threshold", ransac_inlier_threshold},
              {"scans_sampled", scans},
              {"median_points", median_points},
              {"median_range_m", median_range},
              {"p90_range_m", p90_range},
              {"trajectory_extent_m", trajectory_extent},
              {"scene_extent_m", scene_extent},
              {"median_cells", median_cells},
              {"limited_by", limited_by}});
  return j;
}

int stride8_cells(const std::vector<Eigen::Vector3f>& scan, float voxel) {
  return static_cast<int>(pool_to_stride(voxelize(scan, voxel).coords, kStride).coords.size());
}

SceneGeometry choose_scene_geometry(const std::vector<std::vector<Eigen::Vector3f>>& scans,
                                    const std::vector<Eigen::Vector3d>& positions, const SceneGeometryRule& rule) {
  SceneGeometry g;
  g.mode = "auto";
  std::vector<double> points, med_range, far_range;
  std::vector<const std::vector<Eigen::Vector3f>*> used;
  for (const auto& s : scans) {
    std::vector<double> r;
    r.reserve(s.size());
    for (const Eigen::Vector3f& p : s)
      if (p.allFinite()) r.push_back(p.cast<double>().norm());
    if (r.empty()) continue;
    points.push_back(static_cast<double>(r.size()));
    med_range.push_back(quantile(r, 0.5));
    far_range.push_back(quantile(r, 0.9));
    used.push_back(&s);
  }
  if (used.empty()) throw std::invalid_argument("scene geometry: no training scan has a finite point");
  g.scans = static_cast<int>(used.size());
  g.median_points = quantile(points, 0.5);
  g.median_range = quantile(med_range, 0.5);
  g.p90_range = quantile(far_range, 0.5);
  if (!positions.empty()) {
    Eigen::Vector2d lo = positions[0].head<2>(), hi = lo;
    for (const auto& p : positions) lo = lo.cwiseMin(p.head<2>()), hi = hi.cwiseMax(p.head<2>());
    g.trajectory_extent = (hi - lo).maxCoeff();
  }
  g.scene_extent = g.trajectory_extent + 2 * g.p90_range;

  // Cells small relative to what a scan sees and to the mapped area.
  const double v_range = g.p90_range / (kStride * rule.far_range_cells);
  const double v_extent = g.scene_extent / (kStride * rule.extent_cells);
  double v = std::min(v_range, v_extent);
  g.limited_by = v_range <= v_extent ? "far_range" : "extent";
  v = std::clamp(v, rule.min_voxel, rule.max_voxel);

  // Enough cells (correspondences) per typical scan, as far as its points allow.
  const double target = std::min(static_cast<double>(rule.target_cells), g.median_points / rule.points_per_cell);
  auto median_cells = [&](double voxel) {
    std::vector<double> n;
    for (const auto* s : used) n.push_back(stride8_cells(*s, static_cast<float>(voxel)));
    return quantile(n, 0.5);
  };
  double cells = median_cells(v);
  while (cells < target && v > rule.min_voxel) {
    v = std::max(rule.min_voxel, v * 0.8);
    cells = median_cells(v);
    g.limited_by = "cells";
  }
  // Rounded down to 5 mm (readable manifests; never fewer cells than the loop found).
  const double rounded = std::clamp(std::floor(v / 0.005 + 1e-6) * 0.005, rule.min_voxel, rule.max_voxel);
  set_thresholds(g, rounded);
  if (rounded <= rule.min_voxel) g.limited_by = "min_voxel";
  if (rounded >= rule.max_voxel) g.limited_by = "max_voxel";
  g.median_cells = median_cells(g.voxel_size);
  return g;
}

SceneGeometry scene_geometry_for(const JobConfig& c, const TrainSet& set, const SceneGeometryRule& rule) {
  if (c.scene_geometry != SceneGeometryMode::kAuto) {
    SceneGeometry g;
    g.voxel_size = c.voxel_size;
    g.cell_size = kStride * static_cast<double>(c.voxel_size);
    return g;  // thresholds unset: the Localizer's options, exactly as before
  }
  const std::size_t n = set.scans.size(), k = std::min<std::size_t>(n, static_cast<std::size_t>(rule.max_scans));
  std::vector<std::vector<Eigen::Vector3f>> scans;
  for (std::size_t i = 0; i < k; ++i) scans.push_back(set.cloud(i * n / k).xyz);
  std::vector<Eigen::Vector3d> positions;
  for (const ScanRef& s : set.scans) positions.push_back(s.T_world_lidar.translation());
  return choose_scene_geometry(scans, positions, rule);
}

}  // namespace reloc::trainer
