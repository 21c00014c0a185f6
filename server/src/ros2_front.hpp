#pragma once
// The ROS 2 front: configured robot namespaces publish sensor_msgs/PointCloud2 on rt/NS/points
// and get geometry_msgs/PoseWithCovarianceStamped on rt/NS/reloc/pose plus a
// diagnostic_msgs/DiagnosticArray per scan on rt/diagnostics. A cloud becomes the same internal
// ScanRequest the native topic carries (robot id "ros2:NS"), so validation, queue, batching and
// back-pressure are the native path's; only decoding and the answer's shape differ.
#include <Ros2PubSubTypes.h>

#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "reloc/common/pointcloud2.hpp"
#include "server_impl.hpp"

namespace reloc::server {

inline constexpr const char* kRos2RobotPrefix = "ros2:";
inline constexpr const char* kRos2DiagnosticsTopic = "rt/diagnostics";
inline constexpr const char* kRos2PointsReaderQos = "ros2_points_reader";
inline constexpr const char* kRos2PoseWriterQos = "ros2_pose_writer";
inline constexpr const char* kRos2DiagnosticsWriterQos = "ros2_diagnostics_writer";

// NS with leading/trailing '/' removed; empty when NS is not a valid ROS 2 namespace
// (letters, digits, '_', '/' between tokens, a token not starting with a digit).
std::string normalize_ros2_namespace(const std::string& ns);

// The solver's covariance (row-major 6x6 over [rx ry rz tx ty tz], right perturbation in the
// LiDAR frame) as ROS wants it: over [x y z roll pitch yaw] about the fixed (world) axes.
void ros2_covariance(const double rot_trans[36], const double q_xyzw[4], double out[36]);

class Ros2Front : public fdds::DataReaderListener {
 public:
  explicit Ros2Front(Server::Impl& server) : s_(server) {}
  // Creates the readers and writers (robots from the server options). Throws DdsError.
  void start();
  // Stops taking clouds (listeners off); writers stay until the participant goes.
  void stop();
  // Publishes the answer when `rep` belongs to a ROS 2 robot; false for native robots.
  bool answer(const msg::PoseReply& rep);
  void on_data_available(fdds::DataReader* reader) override;

 private:
  struct Robot {
    std::string ns, scene;
    fdds::DataReader* reader = nullptr;
    fdds::DataWriter* pose_writer = nullptr;
  };
  void take_cloud(Robot& robot, sensor_msgs::msg::dds_::PointCloud2_& cloud);
  void publish_diagnostic(const Robot& robot, uint8_t level, const std::string& message,
                          const builtin_interfaces::msg::dds_::Time_& stamp,
                          const std::vector<std::pair<std::string, std::string>>& values);
  std::string scene_for(const Robot& robot) const;
  std::string map_frame(const std::string& scene) const;

  Server::Impl& s_;
  std::map<std::string, std::unique_ptr<Robot>> robots_;  // by ns
  std::map<fdds::DataReader*, Robot*> by_reader_;
  fdds::DataWriter* diag_writer_ = nullptr;
  std::atomic<uint64_t> next_id_{1};
};

}  // namespace reloc::server
