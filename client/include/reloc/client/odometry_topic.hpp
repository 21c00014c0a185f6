#pragma once
// A robot's ROS 2 odometry (nav_msgs/Odometry over DDS, e.g. from its wheel or LiDAR odometry
// node) turned into the motion between two of its scans, for the server's per-robot track
// (issue #16; reloc_client live --odometry-topic). Messages are timed by their arrival, as the
// scans are (a revolution at its completion), so the robot's clocks need not agree with ours.
#include <Eigen/Geometry>
#include <atomic>
#include <chrono>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "reloc/core/pose_tracker.hpp"
#include "reloc/dds/participant.hpp"

namespace reloc::client {

struct OdometryTopicOptions {
  std::string topic;  // ROS 2 name, e.g. /robot1/odom (the DDS topic rt/robot1/odom)
  Eigen::Isometry3d T_base_lidar = Eigen::Isometry3d::Identity();  // the LiDAR in the odometry's child frame
  // The covariance sent with each motion (a nav_msgs pose covariance is of the absolute pose, not of
  // a step): 1 sigma per metre travelled and per radian turned, never below the floors.
  double sigma_t_per_m = 0.02;
  double sigma_r_per_m = 0.002;  // rad per metre
  double sigma_r_per_rad = 0.05;
  double min_sigma_t = 0.01;  // m
  double min_sigma_r = 0.001;  // rad
  double max_age_s = 0.5;  // the latest message older than this at a scan: no motion (stale odometry)
  std::string validate() const;  // empty when valid, else the bad field
};

// "x,y,z,roll,pitch,yaw" (m, rad) -> T_base_lidar; throws std::invalid_argument.
Eigen::Isometry3d parse_extrinsic(const std::string& text);
// The step covariance the options give for a motion (diagonal over [rot; trans]).
Matrix6d odometry_step_covariance(const OdometryTopicOptions& o, const Eigen::Isometry3d& T_prev_curr);

class OdometryTopic {
 public:
  OdometryTopic(const dds::DdsConfig& dds, OdometryTopicOptions options);  // throws on bad options, DDS
  ~OdometryTopic();
  OdometryTopic(const OdometryTopic&) = delete;
  OdometryTopic& operator=(const OdometryTopic&) = delete;

  // The LiDAR's motion T_prev_curr since the previous call, in the LiDAR frame, with its
  // covariance. None on the first call, and when no message arrived within max_age_s (the next
  // call measures from the pose this call saw, if any).
  std::optional<OdometryStep> motion_since_last_scan();
  uint64_t messages() const;  // received
  uint64_t refused() const;  // messages with a non-finite pose or a non-unit quaternion

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace reloc::client
