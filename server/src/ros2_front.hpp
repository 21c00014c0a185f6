#pragma once
// The ROS 2 front: configured robot namespaces publish sensor_msgs/PointCloud2 on rt/NS/points
// (or, found by discovery, on a topic matching a pattern) and get geometry_msgs/PoseWithCovarianceStamped on rt/NS/reloc/pose plus a
// diagnostic_msgs/DiagnosticArray per scan on rt/diagnostics. A cloud becomes the same internal
// ScanRequest the native topic carries (robot id "ros2:NS"), so validation, queue, batching and
// back-pressure are the native path's; only decoding and the answer's shape differ. With
// --ros2-odometry each robot's nav_msgs/Odometry on rt/NS/<topic> becomes the motion hint of its
// next cloud, so it is tracked as a native robot that sends MotionHints (issue #16), and the fused
// pose goes out on rt/NS/reloc/tracked_pose.
#include <Ros2PubSubTypes.h>

#include <fastdds/dds/domain/DomainParticipantListener.hpp>

#include <atomic>
#include <condition_variable>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <shared_mutex>
#include <string>
#include <thread>

#include "reloc/dds/odometry.hpp"
#include "reloc/io/pointcloud2.hpp"
#include "server_impl.hpp"

namespace reloc::server {

inline constexpr const char* kRos2RobotPrefix = "ros2:";
inline constexpr const char* kRos2DiagnosticsTopic = "rt/diagnostics";
inline constexpr const char* kRos2PointsReaderQos = "ros2_points_reader";
inline constexpr const char* kRos2PoseWriterQos = "ros2_pose_writer";
inline constexpr const char* kRos2OdometryReaderQos = "ros2_odometry_reader";
inline constexpr const char* kRos2DiagnosticsWriterQos = "ros2_diagnostics_writer";
inline constexpr const char* kRos2PointCloud2Type = "sensor_msgs::msg::dds_::PointCloud2_";

// NS with leading/trailing '/' removed; empty when NS is not a valid ROS 2 namespace
// (letters, digits, '_', '/' between tokens, a token not starting with a digit).
std::string normalize_ros2_namespace(const std::string& ns);

// Empty when PATTERN is a valid discovery pattern ("/*/points", "/fleet/**/lidar/points": tokens
// separated by '/', each a ROS 2 name token, '*' or '**'; the last token literal), else why not.
std::string validate_ros2_topic_pattern(const std::string& pattern);
// The namespace of a robot publishing on ROS 2 topic TOPIC ("/fleet/r1/points") when TOPIC matches
// PATTERN: the topic without its last token ("fleet/r1"); empty when it does not match.
std::string ros2_namespace_for_topic(const std::string& pattern, const std::string& topic);

// The solver's covariance (row-major 6x6 over [rx ry rz tx ty tz], right perturbation in the
// LiDAR frame) as ROS wants it: over [x y z roll pitch yaw] about the fixed (world) axes.
void ros2_covariance(const double rot_trans[36], const double q_xyzw[4], double out[36]);

class Ros2Front : public fdds::DataReaderListener {
 public:
  explicit Ros2Front(Server::Impl& server) : s_(server), discovery_(*this) {}
  ~Ros2Front() override;
  // Creates the readers and writers of the configured robots, then listens for PointCloud2
  // publications when discovery patterns are given. Throws DdsError.
  void start();
  // Stops taking clouds and discovering (listeners off, discovery thread joined); writers stay
  // until the participant goes. Idempotent.
  void stop();
  // Publishes the answer when `rep` belongs to a ROS 2 robot; false for native robots.
  bool answer(const msg::PoseReply& rep);
  // The same for a track step (--ros2-odometry): the fused pose on rt/NS/reloc/tracked_pose while
  // the track has one (global or tracking); false for native robots.
  bool answer_track(const msg::TrackReply& rep);
  void on_data_available(fdds::DataReader* reader) override;

 private:
  struct Robot {
    std::string ns, scene, points_topic;  // points_topic: the DDS name, "rt/NS/points"
    fdds::DataReader* reader = nullptr;
    fdds::DataWriter* pose_writer = nullptr;
    // --ros2-odometry: its odometry, the motion since its previous cloud, the fused pose's writer.
    fdds::DataReader* odometry_reader = nullptr;
    fdds::DataWriter* tracked_pose_writer = nullptr;
    std::unique_ptr<dds::OdometryFollower> odometry;
    uint64_t last_tracked_id = 0;  // the previous cloud that went to the track (the DDS thread's)
    // A track step's outcome, from its TrackReply (written first) to the cloud's diagnostic.
    mutable std::mutex track_mutex;
    mutable std::map<uint64_t, std::vector<std::pair<std::string, std::string>>> track_values;
  };
  // Discovery callbacks come on Fast DDS's discovery thread, where creating entities is not safe:
  // they only queue the topic for discovery_loop.
  struct DiscoveryListener : fdds::DomainParticipantListener {
    explicit DiscoveryListener(Ros2Front& front) : front(front) {}
    void on_publisher_discovery(fdds::DomainParticipant*,
                                eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) override;
    Ros2Front& front;
  };
  // Writer, then reader (a cloud that arrives finds its pose writer). Caller holds robots_mutex_
  // exclusively. Throws DdsError.
  Robot& add_robot(const std::string& ns, const std::string& scene, const std::string& points_topic);
  void discovery_loop();
  void discovered(const std::string& dds_topic);
  void take_cloud(Robot& robot, sensor_msgs::msg::dds_::PointCloud2_& cloud);
  // The cloud's motion since the robot's previous one, into the track table as its hint.
  void hint_track(Robot& robot, const std::string& robot_id, uint64_t request_id, Clock::time_point received);
  const Robot* robot_of(const std::string& robot_id) const;  // null: not a ROS 2 robot of ours
  // `extra` (the track step's values) follows `values` in the status.
  void publish_diagnostic(const Robot& robot, uint8_t level, const std::string& message,
                          const builtin_interfaces::msg::dds_::Time_& stamp,
                          const std::vector<std::pair<std::string, std::string>>& extra,
                          const std::vector<std::pair<std::string, std::string>>& values);
  std::string scene_for(const Robot& robot) const;
  std::string map_frame(const std::string& scene) const;

  Server::Impl& s_;
  // Written by start() and discovery, read by DDS threads (clouds) and workers (answers).
  mutable std::shared_mutex robots_mutex_;
  std::map<std::string, std::unique_ptr<Robot>> robots_;  // by ns
  std::map<fdds::DataReader*, Robot*> by_reader_;
  std::map<fdds::DataReader*, Robot*> by_odometry_reader_;
  DiscoveryListener discovery_;
  std::mutex discovery_mutex_;
  std::condition_variable discovery_cv_;
  std::deque<std::string> discovered_topics_;  // DDS topic names, not yet looked at
  bool discovery_stop_ = false;
  std::thread discovery_thread_;
  fdds::DataWriter* diag_writer_ = nullptr;
  std::atomic<uint64_t> next_id_{1};
  std::atomic<bool> stopped_{false};
};

}  // namespace reloc::server
