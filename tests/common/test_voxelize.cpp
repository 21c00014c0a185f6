#include <gtest/gtest.h>

#include <random>

#include "reloc/core/voxelize.hpp"

using namespace reloc;

TEST(Voxelize, CountsMeansAndRepresentatives) {
  // Two points in voxel (0,0,0), one in (-1,0,0), one in (4,0,0) at 0.25 m.
  const std::vector<Eigen::Vector3f> pts = {
      {0.05f, 0.1f, 0.2f}, {1.1f, 0.f, 0.f}, {-0.1f, 0.f, 0.f}, {0.15f, 0.2f, 0.0f}};
  const VoxelGrid g = voxelize(pts, 0.25f);
  ASSERT_EQ(g.size(), 3u);
  EXPECT_EQ(g.coords[0], Eigen::Vector3i(-1, 0, 0));  // sorted lexicographically
  EXPECT_EQ(g.coords[1], Eigen::Vector3i(0, 0, 0));
  EXPECT_EQ(g.coords[2], Eigen::Vector3i(4, 0, 0));
  EXPECT_EQ(g.counts[1], 2);
  EXPECT_TRUE(g.mean[1].isApprox(Eigen::Vector3f(0.1f, 0.15f, 0.1f)));
  EXPECT_TRUE(g.representative[1].isApprox(pts[0]));  // first in input order
  EXPECT_EQ(g.point_to_voxel, (std::vector<int>{1, 2, 0, 1}));
}

TEST(Voxelize, SkipsNonFiniteAndRejectsBadSize) {
  const std::vector<Eigen::Vector3f> pts = {{NAN, 0, 0}, {1, 1, 1}, {INFINITY, 0, 0}};
  const VoxelGrid g = voxelize(pts, 0.5f);
  EXPECT_EQ(g.size(), 1u);
  EXPECT_EQ(g.point_to_voxel[0], -1);
  EXPECT_EQ(g.point_to_voxel[2], -1);
  EXPECT_THROW(voxelize(pts, 0.f), std::invalid_argument);
  EXPECT_THROW(voxelize(pts, -1.f), std::invalid_argument);
  EXPECT_EQ(voxelize(std::vector<Eigen::Vector3f>{}, 0.25f).size(), 0u);
}

TEST(Voxelize, DeterministicUnderShuffle) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-50, 50);
  std::vector<Eigen::Vector3f> pts(20000);
  for (auto& p : pts) p = {u(rng), u(rng), u(rng) * 0.1f};
  const VoxelGrid a = voxelize(pts, 0.25f);
  std::shuffle(pts.begin(), pts.end(), rng);
  const VoxelGrid b = voxelize(pts, 0.25f);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a.coords[i], b.coords[i]);
    EXPECT_EQ(a.counts[i], b.counts[i]);
    EXPECT_TRUE(a.mean[i].isApprox(b.mean[i], 1e-5f));
  }
}

TEST(Voxelize, PoolToStrideFloorsNegativesAndAveragesValues) {
  const std::vector<Eigen::Vector3i> fine = {{0, 0, 0}, {7, 7, 7}, {8, 0, 0}, {-1, 0, 0}, {-8, 0, 0}, {-9, 0, 0}};
  const PooledCells c = pool_to_stride(fine, 8);
  ASSERT_EQ(c.coords.size(), 4u);  // (-2,0,0), (-1,0,0), (0,0,0), (1,0,0)
  EXPECT_EQ(c.coords[0], Eigen::Vector3i(-2, 0, 0));
  EXPECT_EQ(c.coords[1], Eigen::Vector3i(-1, 0, 0));
  EXPECT_EQ(c.fine_to_coarse, (std::vector<int>{2, 2, 3, 1, 1, 0}));
  EXPECT_EQ(c.counts, (std::vector<int>{1, 2, 2, 1}));
  const std::vector<Eigen::Vector3f> vals = {{0, 0, 0}, {2, 2, 2}, {5, 5, 5}, {1, 0, 0}, {3, 0, 0}, {9, 9, 9}};
  const auto m = pool_mean(c, vals);
  EXPECT_TRUE(m[2].isApprox(Eigen::Vector3f(1, 1, 1)));
  EXPECT_TRUE(m[1].isApprox(Eigen::Vector3f(2, 0, 0)));
  EXPECT_THROW(pool_mean(c, {{0, 0, 0}}), std::invalid_argument);
  EXPECT_EQ(coarse_coord({-1, -8, 15}, 8), Eigen::Vector3i(-1, -1, 1));
}
