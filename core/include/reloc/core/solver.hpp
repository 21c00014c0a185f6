#pragma once
// Robust pose from 3D-3D correspondences (LiDAR-frame point -> predicted world point):
// SC2-PCR (Chen et al., CVPR 2022) and classic 3-point RANSAC as the baseline.
//
// Both solvers first drop pairs with a non-finite coordinate. SC2-PCR then uses at most
// max_correspondences of the rest, chosen by a seeded uniform random subset without replacement
// (partial Fisher-Yates on splitmix64 seeded by Sc2PcrParams::seed; same input size + seed = same
// subset on every platform), never "the first N". The final pose is evaluated on ALL finite input
// pairs: inliers (residual < inlier_threshold), their count, ratio and mean residual, and
// `covariance`, the Gauss-Newton approximation sigma^2 (J^T J)^-1 over the inliers, with J the
// 3x6 residual Jacobian of r = T·exp([w; v])·p - q at 0 (right perturbation: rotation w, then
// translation v, both in the LiDAR frame) and sigma^2 = sum r^2 / (3n - 6).
// valid = false (with `reason`) for: size mismatch, < 3 finite pairs, all source or target points
// coincident/collinear, no hypothesis with >= 3 inliers, or inliers that do not fix all 6 DOF.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace reloc {

struct SolverResult {
  bool valid = false;
  std::string reason;  // why not valid (empty when valid)
  Eigen::Isometry3d T_world_lidar = Eigen::Isometry3d::Identity();
  std::vector<int> inliers;  // indices into the input correspondences
  int num_correspondences = 0;  // input size
  int num_used = 0;  // after subsampling to max_correspondences
  int num_inliers = 0;
  double inlier_ratio = 0;  // num_inliers / num_correspondences
  double mean_residual = 0;  // mean inlier residual (m)
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();  // [rot; trans]
  int iterations = 0;  // hypotheses evaluated (RANSAC: samples drawn)
  double time_ms = 0;  // wall time of the whole call
};

struct Sc2PcrParams {
  double d_thre = 2.0;  // first-order compatibility: |‖pi-pj‖ - ‖qi-qj‖| < d_thre (m)
  int power_iterations = 10;  // power iterations for the leading eigenvector
  double seed_ratio = 0.1;  // fraction of correspondences kept as seeds after NMS
  int k1 = 40;  // first-stage consensus set size per seed
  int k2 = 20;  // second-stage consensus set size per seed
  double inlier_threshold = 2.0;  // residual below which a correspondence is an inlier (m)
  int max_correspondences = 2000;  // larger inputs are subsampled (see solver docs for the rule)
  double nms_radius = 0.1;  // seeds closer than this (source side, m) are suppressed (reference: 0.1); 0 = d_thre/2
  bool refine = true;  // final weighted Kabsch on all inliers, iterated
  unsigned seed = 0;  // RNG seed for the subsampling rule
  int num_threads = 0;  // OpenMP threads; 0 = the OpenMP default
  // Empty when valid, else a message naming the bad field.
  std::string validate() const;
};

struct RansacParams {
  double inlier_threshold = 2.0;
  int max_iterations = 10000;
  double confidence = 0.999;  // adaptive stop: iterations so P(all-inlier sample) >= confidence
  double time_budget_ms = 0;  // > 0: stop when spent (used to compare at equal time)
  bool refine = true;  // iterated weighted Kabsch on the inliers of the best hypothesis
  unsigned seed = 0;  // RNG seed for the samples
  int num_threads = 0;  // OpenMP threads scoring a batch of samples; 0 = the OpenMP default
  std::string validate() const;
};

// src: points in the LiDAR frame; dst: matched world points. Never throws on bad data:
// degenerate input returns valid = false with a reason. Throws std::invalid_argument on bad params.
SolverResult solve_sc2pcr(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                          const Sc2PcrParams& params = {});
SolverResult solve_ransac(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                          const RansacParams& params = {});

// A predicted pose (a robot's track, issue #16) the correspondences must agree with: pair i is kept
// when ‖T_world_lidar·src_i − dst_i‖ <= min_radius + k·(sigma_t + sigma_r·‖src_i‖), i.e. when the
// regressed world point lies where the prediction, within its uncertainty, puts the cell.
struct PosePrior {
  Eigen::Isometry3d T_world_lidar = Eigen::Isometry3d::Identity();
  double sigma_t = 0;  // 1-sigma position uncertainty of the prediction (m, largest axis)
  double sigma_r = 0;  // 1-sigma rotation uncertainty (rad, largest axis)
  double k = 3;  // sigmas allowed
  double min_radius = 4;  // m: a correct cell's regression error, whatever the prediction's spread
  int min_kept = 30;  // fewer pairs agree: the prior is ignored (it may be the wrong one)
};
// Indices of the pairs consistent with the prior, or every index when fewer than min_kept are.
std::vector<int> select_by_prior(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                                 const PosePrior& prior);

// Weighted Kabsch/Umeyama (no scale): T minimising sum w ‖T src - dst‖². false if degenerate.
bool weighted_kabsch(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                     const std::vector<int>& idx, const std::vector<double>* weights, Eigen::Isometry3d& out);

}  // namespace reloc
