// dds::OdometryFollower: the motion between two scans from a robot's nav_msgs/Odometry, as the
// server's ROS 2 front and reloc_client live use it.
#include <Ros2.h>
#include <gtest/gtest.h>

#include "reloc/dds/odometry.hpp"

namespace {

using reloc::dds::OdometryFollower;
using namespace std::chrono_literals;

nav_msgs::msg::dds_::Odometry_ odometry_at(double x, double yaw) {
  nav_msgs::msg::dds_::Odometry_ m;
  m.pose().pose().position().x(x);
  m.pose().pose().orientation().z(std::sin(yaw / 2));
  m.pose().pose().orientation().w(std::cos(yaw / 2));
  return m;
}

TEST(OdometryFollower, GivesTheLidarsMotionBetweenScansAndNoneWhenStale) {
  reloc::dds::OdometryModel model;
  model.T_base_lidar = reloc::dds::parse_extrinsic("1,0,2,0,0,0");  // the LiDAR 1 m ahead of the base
  OdometryFollower f(model);
  const auto t0 = OdometryFollower::Clock::now();
  EXPECT_FALSE(f.motion_since_last_scan(t0));  // nothing yet
  ASSERT_TRUE(f.add(odometry_at(0, 0), t0));
  EXPECT_FALSE(f.motion_since_last_scan(t0 + 10ms));  // the first scan: the start of the motion
  // The base turns 90 degrees on the spot: the LiDAR, 1 m ahead, moves on a circle.
  ASSERT_TRUE(f.add(odometry_at(0, M_PI / 2), t0 + 100ms));
  const auto step = f.motion_since_last_scan(t0 + 110ms);
  ASSERT_TRUE(step);
  EXPECT_NEAR(step->T_prev_curr.translation().x(), -1.0, 1e-9);
  EXPECT_NEAR(step->T_prev_curr.translation().y(), 1.0, 1e-9);
  EXPECT_NEAR(Eigen::AngleAxisd(step->T_prev_curr.linear()).angle(), M_PI / 2, 1e-9);
  // sigma_r = 0.002 rad/m x sqrt(2) m + 0.05 x pi/2; sigma_t = 0.02 x sqrt(2) m.
  EXPECT_NEAR(step->covariance(0, 0), std::pow(0.002 * std::sqrt(2.0) + 0.05 * M_PI / 2, 2), 1e-12);
  EXPECT_NEAR(step->covariance(3, 3), std::pow(0.02 * std::sqrt(2.0), 2), 1e-12);
  // No message for longer than max_age_s: no motion, and the next scan starts afresh.
  EXPECT_FALSE(f.motion_since_last_scan(t0 + 700ms));
  ASSERT_TRUE(f.add(odometry_at(3, 0), t0 + 800ms));
  EXPECT_FALSE(f.motion_since_last_scan(t0 + 810ms));
  EXPECT_EQ(f.messages(), 3u);
}

TEST(OdometryFollower, RefusesBrokenMessagesAndModels) {
  OdometryFollower f{reloc::dds::OdometryModel{}};
  auto bad = odometry_at(0, 0);
  bad.pose().pose().orientation().w(2.0);  // not a unit quaternion
  EXPECT_FALSE(f.add(bad, OdometryFollower::Clock::now()));
  bad = odometry_at(std::nan(""), 0);
  EXPECT_FALSE(f.add(bad, OdometryFollower::Clock::now()));
  EXPECT_EQ(f.refused(), 2u);
  EXPECT_FALSE(f.motion_since_last_scan(OdometryFollower::Clock::now()));
  reloc::dds::OdometryModel m;
  m.min_sigma_t = 0;
  EXPECT_THROW(OdometryFollower{m}, std::invalid_argument);
  EXPECT_THROW(reloc::dds::parse_extrinsic("1,2,3,0,0,x"), std::invalid_argument);
}

}  // namespace
