// The ROS 2 front's pure parts: covariance from the solver's frame/order to ROS's, namespaces,
// discovery patterns.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "ros2_front.hpp"

namespace reloc::server {
namespace {

TEST(Ros2Front, CovarianceIsReorderedToTransRotAndRotatedToTheMapAxes) {
  double c[36] = {0};
  // Solver order [rx ry rz tx ty tz] in the LiDAR frame: var(rx) = 1, var(tx) = 4, cov(rz, ty) = 0.5.
  c[0 * 6 + 0] = 1;
  c[3 * 6 + 3] = 4;
  c[2 * 6 + 4] = c[4 * 6 + 2] = 0.5;
  c[1 * 6 + 1] = c[2 * 6 + 2] = c[4 * 6 + 4] = c[5 * 6 + 5] = 0.01;
  double out[36];
  const double identity[4] = {0, 0, 0, 1};
  ros2_covariance(c, identity, out);
  EXPECT_DOUBLE_EQ(out[0 * 6 + 0], 4);  // x
  EXPECT_DOUBLE_EQ(out[3 * 6 + 3], 1);  // roll
  EXPECT_DOUBLE_EQ(out[1 * 6 + 5], 0.5);  // y with yaw
  EXPECT_DOUBLE_EQ(out[5 * 6 + 1], 0.5);
  // LiDAR turned 90 deg about z: its x axis is the map's y, its x rotation the map's y rotation.
  const Eigen::Quaterniond q(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()));
  const double qz[4] = {q.x(), q.y(), q.z(), q.w()};
  ros2_covariance(c, qz, out);
  EXPECT_NEAR(out[1 * 6 + 1], 4, 1e-12);  // var(y)
  EXPECT_NEAR(out[0 * 6 + 0], 0.01, 1e-12);
  EXPECT_NEAR(out[4 * 6 + 4], 1, 1e-12);  // var(pitch)
  EXPECT_NEAR(out[3 * 6 + 3], 0.01, 1e-12);
  EXPECT_NEAR(out[0 * 6 + 5], -0.5, 1e-12);  // LiDAR ty = map -x, with yaw
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) EXPECT_NEAR(out[i * 6 + j], out[j * 6 + i], 1e-12);
}

TEST(Ros2Front, NamespacesAreNormalizedOrRefused) {
  EXPECT_EQ(normalize_ros2_namespace("/robot1/"), "robot1");
  EXPECT_EQ(normalize_ros2_namespace("fleet/r_2"), "fleet/r_2");
  EXPECT_EQ(normalize_ros2_namespace(""), "");
  EXPECT_EQ(normalize_ros2_namespace("/"), "");
  EXPECT_EQ(normalize_ros2_namespace("a//b"), "");
  EXPECT_EQ(normalize_ros2_namespace("1robot"), "");
  EXPECT_EQ(normalize_ros2_namespace("fleet/2b"), "");
  EXPECT_EQ(normalize_ros2_namespace("rob-ot"), "");
  EXPECT_EQ(normalize_ros2_namespace("rob ot"), "");
}

TEST(Ros2Front, DiscoveryPatternsAreCheckedBeforeUse) {
  EXPECT_EQ(validate_ros2_topic_pattern("/*/points"), "");
  EXPECT_EQ(validate_ros2_topic_pattern("fleet/**/lidar/points"), "");
  EXPECT_EQ(validate_ros2_topic_pattern("/robot1/points"), "");
  EXPECT_NE(validate_ros2_topic_pattern("/points"), "");  // no namespace
  EXPECT_NE(validate_ros2_topic_pattern("/*/*"), "");  // wildcard leaf
  EXPECT_NE(validate_ros2_topic_pattern("/*//points"), "");  // empty token
  EXPECT_NE(validate_ros2_topic_pattern("/*/points/"), "");
  EXPECT_NE(validate_ros2_topic_pattern("/r*/points"), "");  // partial wildcards are not supported
  EXPECT_NE(validate_ros2_topic_pattern("/*/po-ints"), "");
  EXPECT_NE(validate_ros2_topic_pattern(""), "");
}

TEST(Ros2Front, DiscoveredTopicsMapToTheirNamespace) {
  EXPECT_EQ(ros2_namespace_for_topic("/*/points", "/rover/points"), "rover");
  EXPECT_EQ(ros2_namespace_for_topic("/*/points", "/fleet/rover/points"), "");  // '*' is one token
  EXPECT_EQ(ros2_namespace_for_topic("/**/points", "/fleet/rover/points"), "fleet/rover");
  EXPECT_EQ(ros2_namespace_for_topic("/**/points", "/points"), "");  // '**' is at least one
  EXPECT_EQ(ros2_namespace_for_topic("/fleet/*/lidar/points", "/fleet/r7/lidar/points"), "fleet/r7/lidar");
  EXPECT_EQ(ros2_namespace_for_topic("/fleet/*/points", "/depot/r7/points"), "");
  EXPECT_EQ(ros2_namespace_for_topic("/*/points", "/rover/velodyne_points"), "");
  EXPECT_EQ(ros2_namespace_for_topic("/*/points", "/7rover/points"), "");  // not a ROS 2 namespace
  EXPECT_EQ(ros2_namespace_for_topic("/*/*", "/rover/points"), "");  // invalid pattern matches nothing
  EXPECT_EQ(ros2_namespace_for_topic("/**/x/**/points", "/a/x/b/x/c/points"), "a/x/b/x/c");
}

}  // namespace
}  // namespace reloc::server
