#pragma once
// A robot's ROS 2 odometry topic read for reloc_client live --odometry-topic: its own participant
// and reader feeding a dds::OdometryFollower (reloc/dds/odometry.hpp: the motion between two
// scans, a revolution timed at its completion).
#include <memory>
#include <optional>
#include <string>

#include "reloc/core/pose_tracker.hpp"
#include "reloc/dds/odometry.hpp"
#include "reloc/dds/participant.hpp"

namespace reloc::client {

struct OdometryTopicOptions : dds::OdometryModel {
  std::string topic;  // ROS 2 name, e.g. /robot1/odom (the DDS topic rt/robot1/odom)
  std::string validate() const;  // empty when valid, else the bad field
};

class OdometryTopic {
 public:
  OdometryTopic(const dds::DdsConfig& dds, OdometryTopicOptions options);  // throws on bad options, DDS
  ~OdometryTopic();
  OdometryTopic(const OdometryTopic&) = delete;
  OdometryTopic& operator=(const OdometryTopic&) = delete;

  // See dds::OdometryFollower::motion_since_last_scan (now).
  std::optional<OdometryStep> motion_since_last_scan();
  uint64_t messages() const;  // received
  uint64_t refused() const;  // messages with a non-finite pose or a non-unit quaternion

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace reloc::client
