// Degenerate inputs, parameter validation and the pose covariance.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <functional>
#include <limits>
#include <stdexcept>

#include "reloc/core/solver.hpp"
#include "synthetic_correspondences.hpp"

namespace reloc {
namespace {

using Cloud = std::vector<Eigen::Vector3d>;
using testing::make_synthetic;

// Runs both solvers; each must return valid = false with a non-empty reason.
void expect_invalid(const Cloud& src, const Cloud& dst, const char* what, double thr = 2.0) {
  Sc2PcrParams sp;
  sp.inlier_threshold = thr;
  RansacParams rp;
  rp.inlier_threshold = thr;
  rp.max_iterations = 2000;
  const SolverResult a = solve_sc2pcr(src, dst, sp);
  EXPECT_FALSE(a.valid) << what << " (SC2-PCR)";
  EXPECT_FALSE(a.reason.empty()) << what << " (SC2-PCR)";
  const SolverResult b = solve_ransac(src, dst, rp);
  EXPECT_FALSE(b.valid) << what << " (RANSAC)";
  EXPECT_FALSE(b.reason.empty()) << what << " (RANSAC)";
  EXPECT_EQ(a.num_correspondences, static_cast<int>(src.size()));
}

TEST(SolverDegenerate, SizeMismatch) {
  const auto s = make_synthetic(100, 0.0, 0.0, 1);
  Cloud dst = s.dst;
  dst.pop_back();
  expect_invalid(s.src, dst, "size mismatch");
}

TEST(SolverDegenerate, FewerThanThreePoints) {
  expect_invalid({}, {}, "empty");
  const auto s = make_synthetic(2, 0.0, 0.0, 2);
  expect_invalid(s.src, s.dst, "two points");
}

TEST(SolverDegenerate, CollinearPoints) {
  Cloud src, dst;
  for (int i = 0; i < 200; ++i) {
    src.emplace_back(0.5 * i, 2.0, 1.0);
    dst.emplace_back(10.0, 0.3 * i, -1.0);
  }
  expect_invalid(src, dst, "collinear");
  // Non-collinear source but collinear target: no rigid pose either.
  const auto s = make_synthetic(200, 0.0, 0.0, 3);
  expect_invalid(s.src, dst, "collinear target");
}

TEST(SolverDegenerate, DuplicatedPoints) {
  const Cloud src(300, Eigen::Vector3d(1, 2, 3)), dst(300, Eigen::Vector3d(4, 5, 6));
  expect_invalid(src, dst, "duplicates");
  // Only three distinct points, each repeated: a pose exists but the inliers are one triangle.
  // (valid is allowed here; it must not crash.)
  Cloud s3, d3;
  for (int i = 0; i < 90; ++i) {
    s3.emplace_back(i % 3, (i % 3) * (i % 3), 0.0);
    d3.push_back(s3.back() + Eigen::Vector3d(1, 1, 1));
  }
  (void)solve_sc2pcr(s3, d3);
  (void)solve_ransac(s3, d3);
}

TEST(SolverDegenerate, NonFiniteValues) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  auto s = make_synthetic(50, 0.0, 0.0, 4);
  for (int i = 0; i < 48; ++i) (i % 2 ? s.src[i].y() : s.dst[i].z()) = i % 3 ? nan : inf;
  expect_invalid(s.src, s.dst, "only two finite pairs");
  const Cloud all_nan(10, Eigen::Vector3d::Constant(nan));
  expect_invalid(all_nan, all_nan, "all NaN");
  // A few non-finite pairs among good ones are dropped and the solve succeeds.
  auto g = make_synthetic(300, 0.3, 0.02, 5);
  g.src[3] = Eigen::Vector3d(inf, 0, 0);
  g.dst[10] = Eigen::Vector3d(0, nan, 0);
  const SolverResult r = solve_sc2pcr(g.src, g.dst);
  ASSERT_TRUE(r.valid) << r.reason;
  EXPECT_EQ(r.num_used, 298);
  EXPECT_FALSE(std::binary_search(r.inliers.begin(), r.inliers.end(), 3));
  EXPECT_FALSE(std::binary_search(r.inliers.begin(), r.inliers.end(), 10));
  EXPECT_TRUE(r.T_world_lidar.matrix().allFinite());
}

TEST(SolverDegenerate, ZeroInliers) {
  // Pure noise with a 1 mm threshold: no hypothesis explains >= 3 pairs.
  const auto s = make_synthetic(400, 1.0, 0.0, 6);
  expect_invalid(s.src, s.dst, "zero inliers", 1e-3);
}

TEST(SolverParams, DefaultsAreValid) {
  EXPECT_EQ(Sc2PcrParams{}.validate(), "");
  EXPECT_EQ(RansacParams{}.validate(), "");
}

TEST(SolverParams, BadValuesAreRejectedNamingTheField) {
  const auto s = make_synthetic(50, 0.0, 0.0, 7);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<std::pair<const char*, std::function<void(Sc2PcrParams&)>>> sc2 = {
      {"d_thre", [](Sc2PcrParams& p) { p.d_thre = 0; }},
      {"d_thre", [nan](Sc2PcrParams& p) { p.d_thre = nan; }},
      {"power_iterations", [](Sc2PcrParams& p) { p.power_iterations = 0; }},
      {"seed_ratio", [](Sc2PcrParams& p) { p.seed_ratio = 0; }},
      {"seed_ratio", [](Sc2PcrParams& p) { p.seed_ratio = 1.5; }},
      {"k1", [](Sc2PcrParams& p) { p.k1 = 2; }},
      {"k2", [](Sc2PcrParams& p) { p.k2 = 50; }},  // > k1
      {"inlier_threshold", [](Sc2PcrParams& p) { p.inlier_threshold = -1; }},
      {"max_correspondences", [](Sc2PcrParams& p) { p.max_correspondences = 2; }},
      {"max_correspondences", [](Sc2PcrParams& p) { p.max_correspondences = 1000000; }},
      {"nms_radius", [](Sc2PcrParams& p) { p.nms_radius = -0.5; }},
      {"num_threads", [](Sc2PcrParams& p) { p.num_threads = -1; }},
  };
  for (const auto& [field, mutate] : sc2) {
    Sc2PcrParams p;
    mutate(p);
    EXPECT_NE(p.validate().find(field), std::string::npos) << field << ": " << p.validate();
    EXPECT_THROW(solve_sc2pcr(s.src, s.dst, p), std::invalid_argument) << field;
  }
  const std::vector<std::pair<const char*, std::function<void(RansacParams&)>>> ransac = {
      {"inlier_threshold", [](RansacParams& p) { p.inlier_threshold = 0; }},
      {"max_iterations", [](RansacParams& p) { p.max_iterations = 0; }},
      {"confidence", [](RansacParams& p) { p.confidence = 1.0; }},
      {"confidence", [](RansacParams& p) { p.confidence = 0.0; }},
      {"time_budget_ms", [](RansacParams& p) { p.time_budget_ms = -1; }},
      {"num_threads", [](RansacParams& p) { p.num_threads = -2; }},
      {"time_budget_ms", [](RansacParams& p) { p.time_budget_ms = std::numeric_limits<double>::infinity(); }},
  };
  for (const auto& [field, mutate] : ransac) {
    RansacParams p;
    mutate(p);
    EXPECT_NE(p.validate().find(field), std::string::npos) << field << ": " << p.validate();
    EXPECT_THROW(solve_ransac(s.src, s.dst, p), std::invalid_argument) << field;
  }
}

TEST(Ransac, TimeBudgetAndIterationCapAreHonoured) {
  const auto s = make_synthetic(2000, 0.97, 0.05, 8);  // needs ~37k iterations for 0.999
  RansacParams p;
  p.time_budget_ms = 2.0;
  p.max_iterations = 10000000;
  const SolverResult r = solve_ransac(s.src, s.dst, p);
  EXPECT_LT(r.time_ms, 50.0);
  p.time_budget_ms = 0;
  p.max_iterations = 100;
  const SolverResult c = solve_ransac(s.src, s.dst, p);
  EXPECT_EQ(c.iterations, 100);
}

Eigen::Matrix<double, 6, 6> covariance_at(double sigma, unsigned seed) {
  const auto s = make_synthetic(1000, 0.3, sigma, seed);
  const SolverResult r = solve_sc2pcr(s.src, s.dst);
  EXPECT_TRUE(r.valid) << r.reason;
  return r.covariance;
}

TEST(SolverCovariance, SymmetricPositiveDefiniteAndGrowsWithNoise) {
  const auto lo = covariance_at(0.02, 9);
  const auto hi = covariance_at(0.2, 9);
  for (const auto* c : {&lo, &hi}) {
    EXPECT_LT((*c - c->transpose()).norm(), 1e-12 * c->norm());
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(*c);
    EXPECT_GT(es.eigenvalues().minCoeff(), 0);
  }
  EXPECT_GT(hi.trace(), 20 * lo.trace());  // variance ~ sigma^2: (0.2 / 0.02)^2 = 100
  // Translation std ~ sigma / sqrt(n) for 700 inliers (centre of a ~50 m scene: a bit more).
  const double t_std = std::sqrt(hi.bottomRightCorner<3, 3>().trace() / 3);
  EXPECT_GT(t_std, 0.2 / std::sqrt(700.0) * 0.5);
  EXPECT_LT(t_std, 0.2 / std::sqrt(700.0) * 20);
}

}  // namespace
}  // namespace reloc
