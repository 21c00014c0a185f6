#pragma once
// Robust pose from 3D-3D correspondences (LiDAR-frame point -> predicted world point):
// SC2-PCR (Chen et al., CVPR 2022) and classic 3-point RANSAC as the baseline.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace reloc {

struct SolverResult {
  bool valid = false;
  std::string reason;                  // why not valid (empty when valid)
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // world <- lidar
  std::vector<int> inliers;            // indices into the input correspondences
  int num_correspondences = 0;         // input size
  int num_used = 0;                    // after subsampling to max_correspondences
  int num_inliers = 0;
  double inlier_ratio = 0;             // num_inliers / num_correspondences
  double mean_residual = 0;            // mean inlier residual (m)
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();  // [rot; trans]
  int iterations = 0;                  // hypotheses evaluated
  double time_ms = 0;
};

struct Sc2PcrParams {
  double d_thre = 2.0;          // first-order compatibility: |‖pi-pj‖ - ‖qi-qj‖| < d_thre (m)
  int power_iterations = 10;    // power iterations for the leading eigenvector
  double seed_ratio = 0.1;      // fraction of correspondences kept as seeds after NMS
  int k1 = 40;                  // first-stage consensus set size per seed
  int k2 = 20;                  // second-stage consensus set size per seed
  double inlier_threshold = 2.0;  // residual below which a correspondence is an inlier (m)
  int max_correspondences = 2000; // larger inputs are subsampled (see solver docs for the rule)
  double nms_radius = 0.0;      // seeds closer than this (source side, m) are suppressed; 0 = d_thre/2
  bool refine = true;           // final weighted Kabsch on all inliers, iterated
  unsigned seed = 0;            // RNG seed for the subsampling rule
  int num_threads = 0;          // OpenMP threads; 0 = the OpenMP default
  // Empty when valid, else a message naming the bad field.
  std::string validate() const;
};

struct RansacParams {
  double inlier_threshold = 2.0;
  int max_iterations = 10000;
  double confidence = 0.999;    // adaptive stop: iterations so P(all-inlier sample) >= confidence
  double time_budget_ms = 0;    // > 0: stop when spent (used to compare at equal time)
  bool refine = true;           // iterated weighted Kabsch on the inliers of the best hypothesis
  unsigned seed = 0;            // RNG seed for the samples
  int num_threads = 0;          // OpenMP threads scoring a batch of samples; 0 = the OpenMP default
  std::string validate() const;
};

// src: points in the LiDAR frame; dst: matched world points. Never throws on bad data:
// degenerate input returns valid = false with a reason. Throws std::invalid_argument on bad params.
SolverResult solve_sc2pcr(const std::vector<Eigen::Vector3d>& src,
                          const std::vector<Eigen::Vector3d>& dst, const Sc2PcrParams& params = {});
SolverResult solve_ransac(const std::vector<Eigen::Vector3d>& src,
                          const std::vector<Eigen::Vector3d>& dst, const RansacParams& params = {});

// Weighted Kabsch/Umeyama (no scale): T minimising sum w ‖T src - dst‖². false if degenerate.
bool weighted_kabsch(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                     const std::vector<int>& idx, const std::vector<double>* weights,
                     Eigen::Isometry3d& out);

}  // namespace reloc
