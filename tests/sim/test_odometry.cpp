// Simulated odometry: deterministic, 1 % drift means ~1 % of the distance, and its declared
// covariance covers its noise.
#include <gtest/gtest.h>

#include "reloc/sim/odometry.hpp"

using namespace reloc;
using Poses = std::vector<Pose, Eigen::aligned_allocator<Pose>>;

namespace {
// 400 scans, 1 m apart, on a circle of radius 60 m.
Poses circle_drive() {
  Poses p;
  for (int i = 0; i < 400; ++i) {
    const double a = i / 60.0;
    p.push_back(make_pose(Eigen::Quaterniond(Eigen::AngleAxisd(a + M_PI / 2, Eigen::Vector3d::UnitZ())),
                          {60 * std::cos(a), 60 * std::sin(a), 0}));
  }
  return p;
}
}  // namespace

TEST(SimOdometry, DeterministicStartsAtIdentityAndDriftsByTheGivenFraction) {
  const Poses truth = circle_drive();
  sim::OdometryNoise noise;
  noise.drift = 0.01;
  const auto a = sim::simulate_odometry(truth, noise, 5), b = sim::simulate_odometry(truth, noise, 5),
             c = sim::simulate_odometry(truth, noise, 6);
  ASSERT_EQ(a.size(), truth.size());
  EXPECT_TRUE(a[0].T_prev_curr.isApprox(Eigen::Isometry3d::Identity()));
  EXPECT_TRUE(a[17].T_prev_curr.isApprox(b[17].T_prev_curr));
  EXPECT_FALSE(a[17].T_prev_curr.isApprox(c[17].T_prev_curr));
  // Dead reckoning along the first 100 m: the length error is the scale error, ~1 % of the distance.
  Eigen::Isometry3d dr = truth[0];
  double driven = 0, odo_len = 0;
  for (int i = 1; i <= 100; ++i) {
    dr = dr * a[i].T_prev_curr;
    driven += (truth[i - 1].inverse() * truth[i]).translation().norm();
    odo_len += a[i].T_prev_curr.translation().norm();
  }
  EXPECT_NEAR(std::abs(odo_len - driven) / driven, 0.01, 0.003);
  const double end_err = (dr.translation() - truth[100].translation()).norm();
  EXPECT_GT(end_err, 0.002 * driven);
  EXPECT_LT(end_err, 0.05 * driven);
  noise.drift = 0;
  noise.rot_drift = 0;
  noise.min_sigma_r = noise.min_sigma_t = 0;
  const auto exact = sim::simulate_odometry(truth, noise, 5);
  EXPECT_TRUE(exact[9].T_prev_curr.isApprox(truth[8].inverse() * truth[9], 1e-12));
  noise.drift = -0.1;
  EXPECT_THROW(sim::simulate_odometry(truth, noise, 5), std::invalid_argument);
}

TEST(SimOdometry, DeclaredCovarianceCoversEachStepsError) {
  const Poses truth = circle_drive();
  const auto steps = sim::simulate_odometry(truth, {}, 11);
  double nees = 0;
  for (std::size_t i = 1; i < steps.size(); ++i) {
    const Eigen::Isometry3d rel = truth[i - 1].inverse() * truth[i];
    nees += pose_nees(rel, steps[i].T_prev_curr, steps[i].covariance);
  }
  nees /= static_cast<double>(steps.size() - 1);
  // White noise alone gives 6; the scale error's share is declared on every axis, so a bit less.
  EXPECT_GT(nees, 3.5);
  EXPECT_LT(nees, 6.5);
}
