#pragma once
// Pieces shared by the SC2-PCR and RANSAC solvers (solver_common.cpp). Not a public API.
#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "reloc/core/elapsed.hpp"
#include "reloc/core/solver.hpp"

namespace reloc::solver_detail {

// The finite correspondence pairs of the caller's input, with their original indices.
struct CleanSet {
  std::vector<Eigen::Vector3d> src, dst;
  std::vector<int> orig;  // orig[k] = index of pair k in the caller's input
  int input_size = 0;
};

// Fills `out` with the finite pairs. Returns an empty string, or why the input cannot be solved
// (size mismatch, fewer than 3 finite pairs, all source or all target points collinear/duplicated).
std::string sanitize(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst, CleanSet& out);

// The subsampling rule: if n <= max_n, all of 0..n-1; else a uniform random subset of size max_n
// without replacement (partial Fisher-Yates driven by splitmix64 seeded with `seed`, so the subset
// is identical on every platform and standard library), returned in ascending order.
std::vector<int> subsample_indices(int n, int max_n, unsigned seed);

// splitmix64: small, fast, portable generator (std distributions differ between libraries).
struct SplitMix64 {
  uint64_t state;
  explicit SplitMix64(uint64_t s) : state(s) {}
  uint64_t next() {
    uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  // Uniform in [0, bound) (multiply-shift of the top 32 bits; bias < bound / 2^32, negligible).
  uint32_t below(uint32_t bound) { return static_cast<uint32_t>(((next() >> 32) * bound) >> 32); }
};

// Float structure-of-arrays copy of a subset of a CleanSet, centred on each side's centroid so
// float precision is spent on the scene, not on large world coordinates. Arrays are padded to a
// multiple of 64 entries (for the bit-row kernels); padding entries are never reported.
struct FloatSet {
  int n = 0, padded = 0;
  std::vector<float> px, py, pz, qx, qy, qz;
  Eigen::Vector3d cp = Eigen::Vector3d::Zero(), cq = Eigen::Vector3d::Zero();
  void build(const CleanSet& set, const std::vector<int>& idx);
};

// Number of entries of `fs` with ‖pose·p - q‖ < thr, for a pose in the original frame.
int count_inliers(const FloatSet& fs, const Eigen::Isometry3d& pose, double thr);

// Kabsch on raw arrays (no allocation): pts/weights of length m; weights may be null (uniform).
bool kabsch(const Eigen::Vector3d* src, const Eigen::Vector3d* dst, const double* w, int m, Eigen::Isometry3d& out);

// Iterated weighted Kabsch on all pairs of `set` (the reference post-refinement: inliers of the
// current pose, weights 1 / (1 + (r/thr)^2), stop when the inlier count no longer changes).
Eigen::Isometry3d refine_pose(const CleanSet& set, const Eigen::Isometry3d& init, double thr, int max_iterations = 20);

// Evaluates `pose` on all pairs of `set` and fills inliers, counts, ratio, mean residual, the
// covariance and validity (>= 3 inliers whose geometry constrains all 6 DOF).
void finalize(const CleanSet& set, const Eigen::Isometry3d& pose, double thr, SolverResult& res);

// Gauss-Newton covariance sigma^2 (J^T J)^-1 of a right perturbation T·exp([w; v]) over the pairs
// `idx` of `set`, sigma^2 = sum r^2 / (3n - 6). False if n < 3 or J^T J is singular.
bool pose_covariance(const CleanSet& set, const std::vector<int>& idx, const Eigen::Isometry3d& pose,
                     Eigen::Matrix<double, 6, 6>& cov);

// Threads for the solver's OpenMP regions: `requested` if > 0, else the OpenMP default (1
// without OpenMP).
int thread_count(int requested);

using reloc::ms_since;

}  // namespace reloc::solver_detail
