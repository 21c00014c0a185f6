#include <gtest/gtest.h>

#include <cmath>

#include "reloc/core/geometry.hpp"

using namespace reloc;

TEST(Geometry, LogQuaternionRoundTrip) {
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  const Eigen::Vector3d l = quat_to_log(q);
  // log(q) = axis * angle / 2
  EXPECT_NEAR(l.norm(), 0.35, 1e-12);
  EXPECT_NEAR(log_to_quat(l).angularDistance(q), 0.0, 1e-12);
  // q and -q give the same log (hemisphere w >= 0).
  Eigen::Quaterniond neg(-q.w(), -q.x(), -q.y(), -q.z());
  EXPECT_TRUE(quat_to_log(neg).isApprox(l, 1e-12));
  EXPECT_TRUE(quat_to_log(Eigen::Quaterniond::Identity()).isZero());
}

TEST(Geometry, ComposeAndInvert) {
  const Pose a = make_pose(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ())), {1, 2, 3});
  const Pose b = make_pose(Eigen::Quaterniond(Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitX())), {-4, 0, 1});
  const Pose ab = a * b;
  EXPECT_TRUE((ab * b.inverse()).isApprox(a, 1e-12));
  EXPECT_NEAR(translation_error(a, a.inverse().inverse()), 0.0, 1e-12);
}

TEST(Geometry, KittiRowRoundTrip) {
  const Pose a = make_pose(Eigen::Quaterniond(0.9, 0.1, -0.3, 0.2).normalized(), {10, -5, 2});
  double r[12];
  pose_to_kitti_row(a, r);
  EXPECT_DOUBLE_EQ(r[3], 10);
  EXPECT_DOUBLE_EQ(r[7], -5);
  EXPECT_TRUE(pose_from_kitti_row(r).isApprox(a, 1e-12));
}

TEST(Geometry, ErrorsMatchHandComputedValues) {
  const Pose gt = Pose::Identity();
  Pose est = make_pose(Eigen::Quaterniond(Eigen::AngleAxisd(10.0 * M_PI / 180, Eigen::Vector3d::UnitZ())), {3, 4, 0});
  EXPECT_NEAR(translation_error(gt, est), 5.0, 1e-12);
  EXPECT_NEAR(rotation_error_deg(gt, est), 10.0, 1e-9);
  // 2 acos(|<q,q'>|) is symmetric in the sign of q
  EXPECT_NEAR(rotation_error_deg(est, gt), 10.0, 1e-9);
}

TEST(Geometry, SummaryMedianRecall) {
  const std::vector<double> t = {0.1, 0.4, 1.5, 3.0};
  const std::vector<double> r = {0.5, 2.0, 1.0, 4.0};
  const ErrorSummary s = summarize_errors(t, r);
  EXPECT_EQ(s.count, 4);
  EXPECT_NEAR(s.mean_t, 1.25, 1e-12);
  EXPECT_NEAR(s.median_t, 0.95, 1e-12);
  EXPECT_NEAR(s.mean_r, 1.875, 1e-12);
  EXPECT_NEAR(s.median_r, 1.5, 1e-12);
  EXPECT_NEAR(recall_at(t, r, 0.5, 1.0), 0.25, 1e-12);  // only the first
  EXPECT_NEAR(recall_at(t, r, 2.0, 5.0), 0.75, 1e-12);
  EXPECT_NEAR(recall_at(t, r, 2.0, 5.0, 6), 0.5, 1e-12);  // two failed queries count as misses
  EXPECT_DOUBLE_EQ(median({}), 0.0);
  EXPECT_DOUBLE_EQ(median({3, 1, 2}), 2.0);
}

TEST(Geometry, RollPitchYaw) {
  const Eigen::Matrix3d r = rotation_from_rpy(0, 0, M_PI / 2);
  EXPECT_TRUE((r * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY(), 1e-12));
  const Eigen::Matrix3d p = rotation_from_rpy(0, M_PI / 2, 0);
  EXPECT_TRUE((p * Eigen::Vector3d::UnitX()).isApprox(-Eigen::Vector3d::UnitZ(), 1e-12));
}
