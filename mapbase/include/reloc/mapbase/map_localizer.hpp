#pragma once
// The map-based baseline of the benchmark: a point map built from the training traversals
// (scans placed by their poses), localized with FPFH features + RANSAC (PCL's
// SampleConsensusPrerejective) + ICP refinement, no initial pose. Its storage is the map itself,
// which is what map-free SCR avoids shipping.
#include <memory>
#include <string>
#include <vector>

#include "reloc/io/dataset.hpp"
#include "reloc/core/point_cloud.hpp"

namespace reloc::mapbase {

struct MapParams {
  float map_voxel = 1.0f;  // map downsampling (m)
  float query_voxel = 1.0f;  // query downsampling (m)
  float normal_radius = 2.0f;  // normals for FPFH (m)
  float feature_radius = 4.0f;  // FPFH support (m)
  int ransac_iterations = 50000;
  int correspondence_randomness = 5;  // nearest features per sample point
  float similarity_threshold = 0.8f;  // polygonal edge-length prerejection
  float inlier_distance = 1.5f;  // RANSAC inlier threshold (m)
  float inlier_fraction = 0.25f;  // minimum fraction of query points explained
  float icp_max_distance = 1.0f;
  int icp_iterations = 30;
  unsigned seed = 0;
};

struct MapResult {
  bool valid = false;
  std::string reason;
  Eigen::Isometry3d T_world_lidar = Eigen::Isometry3d::Identity();
  double fitness = 0;  // ICP mean squared distance of matched points
  int query_points = 0;
  double time_ms = 0;
};

class MapLocalizer {
 public:
  // Builds the map from every train sequence of the dataset (optionally every `stride`-th scan).
  static std::unique_ptr<MapLocalizer> build(const Dataset& ds, const MapParams& p, int stride = 1);
  static std::unique_ptr<MapLocalizer> load(const std::string& map_pcd, const MapParams& p);
  ~MapLocalizer();
  void save(const std::string& map_pcd) const;
  std::size_t map_points() const;
  MapResult localize(const PointCloud& scan) const;

 private:
  struct Impl;
  explicit MapLocalizer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace reloc::mapbase
