// Classic RANSAC baseline: minimal samples of 3 correspondences, Kabsch hypothesis, inlier count
// over all finite correspondences, adaptive stop once
//   iterations >= log(1 - confidence) / log(1 - w^3),  w = best inlier count / N,
// capped by max_iterations and (optionally) time_budget_ms. Samples are drawn from one seeded
// splitmix64 stream in batches; a batch is scored in parallel and reduced in sample order, so for
// a given seed the result does not depend on the thread count (unless the time budget cuts in).
// `iterations` counts drawn samples (degenerate, i.e. collinear, samples included).
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "solver_internal.hpp"

namespace reloc {

SolverResult solve_ransac(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                          const RansacParams& params) {
  if (const std::string err = params.validate(); !err.empty()) throw std::invalid_argument("RansacParams: " + err);
  const auto t0 = std::chrono::steady_clock::now();
  SolverResult res;
  res.num_correspondences = static_cast<int>(src.size());
  thread_local solver_detail::CleanSet tl_set;  // reused: keeps its capacity across calls
  solver_detail::CleanSet& set = tl_set;
  if (std::string why = solver_detail::sanitize(src, dst, set); !why.empty()) {
    res.reason = std::move(why);
    res.time_ms = ms_since(t0);
    return res;
  }
  const int n = static_cast<int>(set.src.size());
  res.num_used = n;
  std::vector<int> all(n);
  for (int i = 0; i < n; ++i) all[i] = i;
  solver_detail::FloatSet fs;
  fs.build(set, all);

  constexpr int kBatch = 64;
  const int threads = solver_detail::thread_count(params.num_threads);
  solver_detail::SplitMix64 rng(0xA5A5F00Dull ^ (static_cast<uint64_t>(params.seed) << 32));
  int samples[kBatch][3];
  int fitness[kBatch];
  std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>> poses(kBatch);
  Eigen::Isometry3d best_pose = Eigen::Isometry3d::Identity();
  int best = -1;
  long long needed = params.max_iterations;
  const double log_fail = std::log(1.0 - params.confidence);
  while (res.iterations < needed) {
    const int b = static_cast<int>(std::min<long long>(kBatch, needed - res.iterations));
    for (int k = 0; k < b; ++k) {  // three distinct indices
      int* s = samples[k];
      s[0] = static_cast<int>(rng.below(n));
      do s[1] = static_cast<int>(rng.below(n));
      while (s[1] == s[0]);
      do s[2] = static_cast<int>(rng.below(n));
      while (s[2] == s[0] || s[2] == s[1]);
    }
#pragma omp parallel for schedule(static) num_threads(threads)
    for (int k = 0; k < b; ++k) {
      const Eigen::Vector3d ps[3] = {set.src[samples[k][0]], set.src[samples[k][1]], set.src[samples[k][2]]};
      const Eigen::Vector3d qs[3] = {set.dst[samples[k][0]], set.dst[samples[k][1]], set.dst[samples[k][2]]};
      fitness[k] = solver_detail::kabsch(ps, qs, nullptr, 3, poses[k])
                       ? solver_detail::count_inliers(fs, poses[k], params.inlier_threshold)
                       : -1;
    }
    for (int k = 0; k < b; ++k)
      if (fitness[k] > best) {
        best = fitness[k];
        best_pose = poses[k];
      }
    res.iterations += b;
    if (best > 0) {
      const double w = static_cast<double>(best) / n;
      const double p_good = w * w * w;
      const double need = p_good >= 1.0 ? 0.0 : std::ceil(log_fail / std::log1p(-p_good));
      needed = std::min<long long>(params.max_iterations, static_cast<long long>(std::min(need, 1e12)));
    }
    if (params.time_budget_ms > 0 && ms_since(t0) >= params.time_budget_ms) break;
  }
  if (best < 3) {
    res.reason = best < 0 ? "every RANSAC sample was degenerate (collinear)" : "no hypothesis with >= 3 inliers";
    res.time_ms = ms_since(t0);
    return res;
  }
  Eigen::Isometry3d pose = best_pose;
  if (params.refine) pose = solver_detail::refine_pose(set, pose, params.inlier_threshold);
  solver_detail::finalize(set, pose, params.inlier_threshold, res);
  res.time_ms = ms_since(t0);
  return res;
}

}  // namespace reloc
