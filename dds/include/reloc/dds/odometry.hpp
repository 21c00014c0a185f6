#pragma once
// A robot's ROS 2 odometry (nav_msgs/Odometry, e.g. from its wheel or LiDAR odometry node) turned
// into the LiDAR's motion between two of its scans, for the server's per-robot track (issue #16).
// Shared by the robot side (reloc_client live --odometry-topic) and the server's ROS 2 front
// (--ros2-odometry). Messages are timed by their arrival, as the scans are, so the robot's clock
// need not agree with ours.
#include <Eigen/Geometry>
#include <atomic>
#include <chrono>
#include <mutex>
#include <optional>
#include <string>

#include "reloc/core/pose_tracker.hpp"

namespace nav_msgs::msg::dds_ {
class Odometry_;
}

namespace reloc::dds {

struct OdometryModel {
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

// "x,y,z,roll,pitch,yaw" (m, rad) -> the transform; throws std::invalid_argument.
Eigen::Isometry3d parse_extrinsic(const std::string& text);
// The step covariance the model gives for a motion (diagonal over [rot; trans]).
Matrix6d odometry_step_covariance(const OdometryModel& m, const Eigen::Isometry3d& T_prev_curr);
// T_odom_base of a message; none when its position is not finite or its quaternion not unit.
std::optional<Eigen::Isometry3d> odometry_pose(const nav_msgs::msg::dds_::Odometry_& m);

// The latest odometry pose of one robot, and the motion since the scan before. Thread-safe: DDS
// threads add messages, the scan's thread asks for the motion.
class OdometryFollower {
 public:
  using Clock = std::chrono::steady_clock;
  explicit OdometryFollower(OdometryModel model);  // throws std::invalid_argument on a bad model

  // A message arrived; false (and counted as refused) when its pose is unusable.
  bool add(const nav_msgs::msg::dds_::Odometry_& m, Clock::time_point arrival);
  void add(const Eigen::Isometry3d& T_odom_base, Clock::time_point arrival);
  // The LiDAR's motion T_prev_curr since the previous call, in the LiDAR frame, with its
  // covariance. None on the first call, and when no message arrived within max_age_s (the next
  // call measures from the pose this call saw, if any).
  std::optional<OdometryStep> motion_since_last_scan(Clock::time_point now);
  uint64_t messages() const { return messages_.load(); }  // received
  uint64_t refused() const { return refused_.load(); }  // a non-finite pose or a non-unit quaternion

 private:
  const OdometryModel model_;
  std::mutex mutex_;
  std::optional<std::pair<Eigen::Isometry3d, Clock::time_point>> latest_;  // T_odom_base, arrival
  std::optional<Eigen::Isometry3d> at_last_scan_;  // T_odom_base the previous call used
  std::atomic<uint64_t> messages_{0}, refused_{0};
};

}  // namespace reloc::dds
