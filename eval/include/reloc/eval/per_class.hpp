#pragma once
// Per-class breakdown of the regression error and inlier ratio (paper Table 4): every
// correspondence's stride-8 cell gets the majority simulator label of the scan points in it, and its
// regression error is |pred - T_gt * cell| against the GT pose.
#include <Eigen/Core>
#include <string>
#include <unordered_map>
#include <vector>

#include "reloc/io/dataset.hpp"
#include "reloc/core/point_cloud.hpp"
#include "reloc/io/labels.hpp"
#include "reloc/sim/point_class.hpp"
#include "reloc/eval/correspondences.hpp"

namespace reloc::eval {

struct CellLabel {
  PointClass cls = PointClass::kUnknown;
  bool dynamic = false;  // most of the cell's points carry the dynamic flag
  int points = 0;
};

// The labelled stride cells of one scan, voxelized the way the Localizer does it
// (reloc::voxelize at voxel_size, then pool_to_stride).
class CellClassifier {
 public:
  // Throws std::invalid_argument when labels and points differ in count or sizes are bad.
  CellClassifier(const PointCloud& cloud, const std::vector<PointLabel>& labels, float voxel_size = 0.25f,
                 int stride = 8);
  // The cell holding a LiDAR-frame point (a cell's mean point lies in its cell; a point that
  // rounding put just across a face is given the nearest occupied neighbour within one voxel).
  // nullptr when no occupied cell is that close.
  const CellLabel* classify(const Eigen::Vector3d& lidar_point) const;
  std::size_t cells() const { return cells_.size(); }

 private:
  struct KeyHash {
    std::size_t operator()(const Eigen::Vector3i& k) const {
      return std::size_t(k.x()) * 73856093u ^ std::size_t(k.y()) * 19349663u ^ std::size_t(k.z()) * 83492791u;
    }
  };
  float voxel_size_;
  int stride_;
  std::unordered_map<Eigen::Vector3i, CellLabel, KeyHash> cells_;
};

struct ClassifiedCorrespondence {
  bool matched = false;  // false: no labelled cell found for the record's point
  PointClass cls = PointClass::kUnknown;
  bool dynamic = false;
  double error = 0;  // |pred - T_gt * cell| (m)
  bool inlier = false;
};

std::vector<ClassifiedCorrespondence> classify_records(const std::vector<CorrespondenceRecord>& records,
                                                       const CellClassifier& cells, const Pose& gt);

struct ClassStats {
  std::string name;  // a point_class_name(), or "static", "dynamic", "all"
  int count = 0;
  double median_error = 0;  // m
  double inlier_ratio = 0;  // 0..1
};
// Rows: each class present (by class id), then "static", "dynamic", "all"; unmatched are skipped.
std::vector<ClassStats> class_stats(const std::vector<ClassifiedCorrespondence>& cs);

struct PerClassResult {
  std::vector<ClassStats> stats;
  std::size_t records = 0, unmatched = 0, scans = 0;
};
// Groups records by scan, reads each scan and its labels from the dataset and classifies.
// Throws std::runtime_error for an unknown sequence, index out of range or a sequence without labels.
PerClassResult evaluate_per_class(const std::vector<CorrespondenceRecord>& records, const Dataset& dataset,
                                  float voxel_size = 0.25f, int stride = 8);

}  // namespace reloc::eval
