// Accuracy tests of SC2-PCR and RANSAC on synthetic correspondence sets with a known pose.
#include <gtest/gtest.h>

#include <algorithm>

#include "reloc/core/solver.hpp"
#include "solver_internal.hpp"
#include "synthetic_correspondences.hpp"

namespace reloc {
namespace {

using testing::make_synthetic;
using testing::r_error_deg;
using testing::t_error;

// A 1 cm inlier threshold keeps stray outliers (within 2 m of T p by chance) out of the refinement.
TEST(Sc2Pcr, ExactRecoveryWithoutNoise) {
  const auto s = make_synthetic(1000, 0.5, 0.0, 1);
  Sc2PcrParams p;
  p.inlier_threshold = 0.01;
  const SolverResult r = solve_sc2pcr(s.src, s.dst, p);
  ASSERT_TRUE(r.valid) << r.reason;
  EXPECT_LT(t_error(s.gt, r.T_world_lidar), 1e-6);
  EXPECT_LT((s.gt.linear() - r.T_world_lidar.linear()).norm(), 1e-8);
  EXPECT_LT(r.mean_residual, 1e-6);
  EXPECT_EQ(r.num_used, 1000);
  EXPECT_GT(r.iterations, 0);
  EXPECT_GT(r.time_ms, 0);
  EXPECT_EQ(r.num_inliers, 500);
  const auto clean = make_synthetic(300, 0.0, 0.0, 4);
  const SolverResult c = solve_sc2pcr(clean.src, clean.dst);
  ASSERT_TRUE(c.valid) << c.reason;
  EXPECT_LT(t_error(clean.gt, c.T_world_lidar), 1e-6);
  EXPECT_EQ(c.num_inliers, 300);
}

TEST(Ransac, ExactRecoveryWithoutNoise) {
  const auto s = make_synthetic(1000, 0.5, 0.0, 2);
  RansacParams p;
  p.seed = 3;
  p.inlier_threshold = 0.01;
  const SolverResult r = solve_ransac(s.src, s.dst, p);
  ASSERT_TRUE(r.valid) << r.reason;
  EXPECT_LT(t_error(s.gt, r.T_world_lidar), 1e-6);
  EXPECT_LT((s.gt.linear() - r.T_world_lidar.linear()).norm(), 1e-8);
  EXPECT_GT(r.iterations, 0);
  EXPECT_EQ(r.num_inliers, 500);
}

TEST(Solvers, ErrorWithinNoiseLevel) {
  for (unsigned seed = 10; seed < 13; ++seed) {
    const auto s = make_synthetic(2000, 0.5, 0.05, seed);
    const SolverResult a = solve_sc2pcr(s.src, s.dst);
    ASSERT_TRUE(a.valid) << a.reason;
    EXPECT_LT(t_error(s.gt, a.T_world_lidar), 0.1);
    EXPECT_LT(r_error_deg(s.gt, a.T_world_lidar), 0.5);
    RansacParams rp;
    rp.seed = seed;
    const SolverResult b = solve_ransac(s.src, s.dst, rp);
    ASSERT_TRUE(b.valid) << b.reason;
    EXPECT_LT(t_error(s.gt, b.T_world_lidar), 0.1);
    EXPECT_LT(r_error_deg(s.gt, b.T_world_lidar), 0.5);
  }
}

class Sc2PcrOutliers : public ::testing::TestWithParam<double> {};

TEST_P(Sc2PcrOutliers, CorrectPose) {
  const double ratio = GetParam();
  for (unsigned seed = 20; seed < 25; ++seed) {
    const auto s = make_synthetic(2000, ratio, 0.05, seed);
    const SolverResult r = solve_sc2pcr(s.src, s.dst);
    ASSERT_TRUE(r.valid) << "outliers " << ratio << " seed " << seed << ": " << r.reason;
    EXPECT_LT(t_error(s.gt, r.T_world_lidar), 0.1) << "outliers " << ratio << " seed " << seed;
    EXPECT_LT(r_error_deg(s.gt, r.T_world_lidar), 0.5) << "outliers " << ratio << " seed " << seed;
    const int true_inliers = static_cast<int>(std::count(s.is_inlier.begin(), s.is_inlier.end(), 1));
    EXPECT_GE(r.num_inliers, true_inliers);
  }
}

INSTANTIATE_TEST_SUITE_P(Ratios, Sc2PcrOutliers, ::testing::Values(0.5, 0.8, 0.95));

TEST(Sc2Pcr, InlierSetIsCorrect) {
  const auto s = make_synthetic(2000, 0.8, 0.05, 30);
  Sc2PcrParams p;
  const SolverResult r = solve_sc2pcr(s.src, s.dst, p);
  ASSERT_TRUE(r.valid) << r.reason;
  ASSERT_EQ(static_cast<int>(r.inliers.size()), r.num_inliers);
  EXPECT_TRUE(std::is_sorted(r.inliers.begin(), r.inliers.end()));
  // Every true inlier is found (noise 5 cm << 2 m threshold)...
  std::vector<char> reported(s.src.size(), 0);
  for (int i : r.inliers) {
    ASSERT_GE(i, 0);
    ASSERT_LT(i, 2000);
    reported[i] = 1;
  }
  for (size_t i = 0; i < s.src.size(); ++i) {
    if (s.is_inlier[i]) {
      EXPECT_TRUE(reported[i]) << "missed inlier " << i;
    }
  }
  // ...and a reported outlier can only be one that happens to lie within the threshold.
  for (int i : r.inliers) {
    if (!s.is_inlier[i]) {
      EXPECT_LT((s.gt * s.src[i] - s.dst[i]).norm(), p.inlier_threshold + 0.3);
    }
  }
  EXPECT_DOUBLE_EQ(r.inlier_ratio, r.num_inliers / 2000.0);
  EXPECT_GT(r.mean_residual, 0.02);
  EXPECT_LT(r.mean_residual, 0.2);  // E‖noise‖ = 0.05 * 1.6
}

TEST(Ransac, InlierIndicesRefertoInput) {
  auto s = make_synthetic(500, 0.5, 0.05, 31);
  s.src[7].x() = std::numeric_limits<double>::quiet_NaN();  // dropped, must not shift indices
  RansacParams p;
  const SolverResult r = solve_ransac(s.src, s.dst, p);
  ASSERT_TRUE(r.valid) << r.reason;
  EXPECT_EQ(r.num_used, 499);
  EXPECT_EQ(r.num_correspondences, 500);
  for (int i : r.inliers) {
    EXPECT_NE(i, 7);
    EXPECT_LT((s.gt * s.src[i] - s.dst[i]).norm(), p.inlier_threshold + 0.3);
  }
  for (int i = 0; i < 500; ++i) {
    if (s.is_inlier[i] && i != 7) {
      EXPECT_TRUE(std::binary_search(r.inliers.begin(), r.inliers.end(), i));
    }
  }
}

TEST(Subsampling, RuleIsDeterministicUniformAndSorted) {
  const auto a = solver_detail::subsample_indices(10000, 2000, 5);
  const auto b = solver_detail::subsample_indices(10000, 2000, 5);
  const auto c = solver_detail::subsample_indices(10000, 2000, 6);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  ASSERT_EQ(a.size(), 2000u);
  EXPECT_TRUE(std::is_sorted(a.begin(), a.end()));
  EXPECT_EQ(std::adjacent_find(a.begin(), a.end()), a.end());  // no duplicates
  EXPECT_GE(a.front(), 0);
  EXPECT_LT(a.back(), 10000);
  // Uniform, not "the first N": each fifth of the input gets about a fifth of the picks.
  for (int q = 0; q < 5; ++q) {
    const auto cnt = std::count_if(a.begin(), a.end(), [&](int i) { return i / 2000 == q; });
    EXPECT_NEAR(static_cast<double>(cnt), 400.0, 80.0);
  }
  EXPECT_EQ(solver_detail::subsample_indices(100, 2000, 1).size(), 100u);
}

TEST(Sc2Pcr, SubsamplesLargeInputsDeterministically) {
  // The first 3000 pairs are outliers: "take the first 2000" would fail.
  auto s = make_synthetic(6000, 0.0, 0.05, 40);
  std::mt19937 rng(41);
  for (int i = 0; i < 3000; ++i) s.dst[i] = s.gt * testing::random_scene_point(rng);
  Sc2PcrParams p;
  p.seed = 9;
  const SolverResult r1 = solve_sc2pcr(s.src, s.dst, p);
  const SolverResult r2 = solve_sc2pcr(s.src, s.dst, p);
  ASSERT_TRUE(r1.valid) << r1.reason;
  EXPECT_EQ(r1.num_used, 2000);
  EXPECT_EQ(r1.num_correspondences, 6000);
  EXPECT_LT(t_error(s.gt, r1.T_world_lidar), 0.1);
  EXPECT_LT(r_error_deg(s.gt, r1.T_world_lidar), 0.5);
  EXPECT_GE(r1.num_inliers, 3000);  // evaluated on all inputs, not only the used 2000
  EXPECT_EQ(r1.inliers, r2.inliers);
  EXPECT_TRUE(r1.T_world_lidar.isApprox(r2.T_world_lidar, 0));
}

TEST(Solvers, ResultDoesNotDependOnThreadCount) {
  const auto s = make_synthetic(1500, 0.85, 0.05, 60);
  Sc2PcrParams a, b;
  a.num_threads = 1;
  b.num_threads = 2;
  const SolverResult ra = solve_sc2pcr(s.src, s.dst, a), rb = solve_sc2pcr(s.src, s.dst, b);
  ASSERT_TRUE(ra.valid) << ra.reason;
  EXPECT_TRUE(ra.T_world_lidar.isApprox(rb.T_world_lidar, 0));
  EXPECT_EQ(ra.inliers, rb.inliers);
  RansacParams c, d;
  c.num_threads = 1;
  d.num_threads = 2;
  c.seed = d.seed = 4;
  const SolverResult rc = solve_ransac(s.src, s.dst, c), rd = solve_ransac(s.src, s.dst, d);
  ASSERT_TRUE(rc.valid) << rc.reason;
  EXPECT_TRUE(rc.T_world_lidar.isApprox(rd.T_world_lidar, 0));
  EXPECT_EQ(rc.iterations, rd.iterations);
}

TEST(Sc2Pcr, SmallAndWordBoundarySizes) {
  // Fewer points than k1/k2, and sizes around the 64-bit word of the bit rows.
  for (int n : {3, 4, 7, 63, 64, 65, 128, 129}) {
    const auto s = make_synthetic(n, 0.0, 0.0, 70 + n);
    const SolverResult r = solve_sc2pcr(s.src, s.dst);
    ASSERT_TRUE(r.valid) << "n = " << n << ": " << r.reason;
    EXPECT_LT(t_error(s.gt, r.T_world_lidar), 1e-6) << n;
    EXPECT_EQ(r.num_inliers, n);
    const SolverResult q = solve_ransac(s.src, s.dst);
    ASSERT_TRUE(q.valid) << "n = " << n << ": " << q.reason;
    EXPECT_LT(t_error(s.gt, q.T_world_lidar), 1e-6) << n;
  }
}

TEST(WeightedKabsch, RecoversPoseAndIgnoresZeroWeights) {
  const auto s = make_synthetic(50, 0.2, 0.0, 50);
  std::vector<double> w(50);
  for (int i = 0; i < 50; ++i) w[i] = s.is_inlier[i] ? 0.5 + i % 3 : 0.0;
  Eigen::Isometry3d t;
  ASSERT_TRUE(weighted_kabsch(s.src, s.dst, {}, &w, t));
  EXPECT_LT(t_error(s.gt, t), 1e-8);
  std::vector<int> idx;
  for (int i = 0; i < 50; ++i)
    if (s.is_inlier[i]) idx.push_back(i);
  ASSERT_TRUE(weighted_kabsch(s.src, s.dst, idx, nullptr, t));
  EXPECT_LT(t_error(s.gt, t), 1e-8);
  // Collinear points leave the rotation about the line free.
  std::vector<Eigen::Vector3d> line{{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}};
  EXPECT_FALSE(weighted_kabsch(line, line, {}, nullptr, t));
  EXPECT_FALSE(weighted_kabsch(s.src, s.dst, {0, 1}, nullptr, t));
  const std::vector<double> bad(3, 1.0);
  EXPECT_FALSE(weighted_kabsch(s.src, s.dst, {}, &bad, t));  // weight count mismatch
}

}  // namespace
}  // namespace reloc
