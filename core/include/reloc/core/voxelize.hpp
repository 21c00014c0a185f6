#pragma once
// Grid quantization (0.25 m default) and pooling to a coarser stride (the backbone's stride-8 cells).
#include <Eigen/Core>
#include <vector>

#include "reloc/core/point_cloud.hpp"

namespace reloc {

struct VoxelGrid {
  float voxel_size = 0.25f;
  std::vector<Eigen::Vector3i> coords;  // integer voxel coordinates, sorted lexicographically
  std::vector<Eigen::Vector3f> mean;  // mean of the points in each voxel
  std::vector<Eigen::Vector3f> representative;  // first point (input order) falling in each voxel
  std::vector<int> counts;  // points per voxel
  std::vector<int> point_to_voxel;  // per input point: its voxel index, -1 if non-finite
  std::size_t size() const { return coords.size(); }
};

// Deterministic: output order is sorted by (x, y, z) voxel coordinate whatever the thread count.
// Non-finite points are skipped (point_to_voxel = -1). Throws std::invalid_argument on voxel_size <= 0.
VoxelGrid voxelize(const std::vector<Eigen::Vector3f>& points, float voxel_size = 0.25f);
inline VoxelGrid voxelize(const PointCloud& cloud, float voxel_size = 0.25f) { return voxelize(cloud.xyz, voxel_size); }

// Coarse cell of a fine voxel coordinate at `stride` (floor division, correct for negatives).
Eigen::Vector3i coarse_coord(const Eigen::Vector3i& c, int stride);

struct PooledCells {
  int stride = 8;
  std::vector<Eigen::Vector3i> coords;  // coarse coordinates, sorted lexicographically
  std::vector<int> fine_to_coarse;  // per fine voxel: its coarse cell
  std::vector<int> counts;  // fine voxels per cell
};
PooledCells pool_to_stride(const std::vector<Eigen::Vector3i>& fine_coords, int stride);

// Mean of `values` (one per fine voxel) per coarse cell: used for labels (world xyz) and for the
// LiDAR-side point of each correspondence.
std::vector<Eigen::Vector3f> pool_mean(const PooledCells& cells, const std::vector<Eigen::Vector3f>& values);

}  // namespace reloc
