#pragma once
// Training data: the selected training scans of a dataset, per-scan inputs and stride-8 labels
// (with augmentation applied to the input after the labels), positive groups and k-means.
// Torch-free.
#include <Eigen/Core>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "reloc/io/dataset.hpp"
#include "reloc/core/voxelize.hpp"
#include "reloc/trainer/job_config.hpp"

namespace reloc::trainer {

struct ScanRef {
  int seq = 0;  // index into TrainSet::sequences
  std::size_t index = 0;  // scan index within its sequence
  Pose T_world_lidar = Pose::Identity();
};

struct TrainSet {
  std::string root, name;
  std::shared_ptr<Dataset> dataset;
  std::vector<const Sequence*> sequences;  // the "train" sequences
  std::vector<ScanRef, Eigen::aligned_allocator<ScanRef>> scans;
  Eigen::Vector3d coord_mean = Eigen::Vector3d::Zero();  // training-position mean
  PointCloud cloud(std::size_t i) const {
    const ScanRef& s = scans[i];
    return sequences[s.seq]->scan(s.index);
  }
  nlohmann::json summary() const;  // for the bundle manifest
};

// Throws JobError naming the directory for a missing/unreadable dataset or one without training
// scans. Every scan_step-th scan of each train sequence, at most max_scans in all (evenly spread).
TrainSet load_train_set(const std::string& root, int scan_step, int max_scans);

// The dataset's "test" sequences as a set for held-out checks: at most max_scans scans, evenly
// spread, coordinates centred on the training set's mean. Empty (no scans) when it has none.
TrainSet heldout_set(const TrainSet& train, int max_scans);

struct Augmentation {
  double yaw = 0, dx = 0, dy = 0;  // radians, metres
  bool identity() const { return yaw == 0 && dx == 0 && dy == 0; }
};
Augmentation sample_augmentation(const AugmentConfig& a, std::mt19937_64& rng);

// One (possibly augmented) training input: the voxel grid of the LiDAR-frame points after the
// augmentation, and per stride-8 cell the mean world coordinate minus coord_mean, computed from the
// un-augmented points (labels first, then the input is augmented).
struct PreparedScan {
  VoxelGrid grid;
  std::vector<Eigen::Vector3f> labels;  // world, minus coord_mean
  std::vector<Eigen::Vector3f> cell_xyz;  // mean LiDAR-frame input point (after augmentation)
};
PreparedScan prepare_scan(const PointCloud& cloud, const Pose& pose, const Eigen::Vector3d& coord_mean,
                          float voxel_size, const Augmentation& aug);

// For every scan: itself followed by the nearest scan (3D position) in each other sequence, at most
// `positives` of them (the ones nearest first).
std::vector<std::vector<int>> positive_groups(const TrainSet& set, int positives);

// Seeded k-means++ + Lloyd on points; returns centres and labels.
struct KMeans {
  std::vector<Eigen::Vector3d> centres;
  std::vector<int> labels;
};
KMeans kmeans(const std::vector<Eigen::Vector3d>& pts, int k, uint64_t seed, int iterations = 100);
// Index of the centre nearest to p (the cluster label of a position).
int nearest_centre(const KMeans& km, const Eigen::Vector3d& p);

// Stage 0's throw-away heads: each drive's scans grouped into segments of about `segment_m` of
// travel (k-means on its scan positions, k = drive length / segment_m, 1..64), so each head
// regresses a stretch of street seen with one heading; a head shared by a drive and its reverse
// had to guess the heading from a local patch (loss 19.4 against 23 at the start after 420 steps).
// segment_m <= 0: one segment per drive.
struct Segments {
  std::vector<int> of_scan;  // segment of each TrainSet scan
  std::vector<Eigen::Vector3d> centre;  // mean scan position per segment (world)
};
Segments segment_scans(const TrainSet& set, double segment_m, uint64_t seed);

// Reproducible per-(seed, stream, index) generators so an epoch's order does not depend on what
// ran before it (needed for --resume to give the same result).
std::mt19937_64 make_rng(uint64_t seed, uint64_t stream, uint64_t index = 0);

}  // namespace reloc::trainer
