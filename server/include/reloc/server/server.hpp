#pragma once
// The localization service: ScanRequest in, exactly one PoseReply out per request (keyed by
// robot_id), a bounded queue with a fair share per robot and immediate overloaded replies (a
// flooding robot is refused, the others keep being served), a worker pool that localizes
// requests that arrived together in one Localizer::localize call, a 1 s ServerStatus heartbeat,
// and hot reload of scene bundles (ModelReady events, SIGHUP rescans) with atomic swaps.
#include <memory>
#include <string>
#include <vector>

#include "reloc/dds/convert.hpp"
#include "reloc/dds/odometry.hpp"
#include "reloc/dds/participant.hpp"
#include "reloc/models/localizer.hpp"
#include "reloc/server/track_table.hpp"

namespace reloc::server {

// A ROS 2 robot namespace served by the ROS 2 front (server/src/ros2_front.hpp).
struct Ros2Robot {
  std::string ns;  // e.g. "robot1": clouds on rt/robot1/points, poses on rt/robot1/reloc/pose
  std::string scene;  // empty: ServerOptions::ros2_default_scene
};

// Robots found by discovery: a PointCloud2 publication whose ROS 2 topic matches `pattern`
// ("/*/points": '*' one namespace token, '**' one or more; the last token is literal) is served,
// its namespace being the topic without its last token.
struct Ros2Discovery {
  std::string pattern;
  std::string scene;  // empty: ServerOptions::ros2_default_scene
};

struct ServerOptions {
  dds::DdsConfig dds;
  std::string server_id;  // empty: <hostname>-<pid>
  std::string backbone_path;  // the loaded backbone: scenes must record its SHA-256
  std::string scenes_dir;  // every scene bundle (*.safetensors) in it
  std::vector<std::string> scene_bundles;  // and/or explicit bundle files
  std::string model_root;  // ModelReady bundles must lie under it (symlinks and
      // '..' resolved); empty: scenes_dir, else the backbone's dir
  // One worker with every core in its torch pool answered faster than one single-threaded worker
  // per core on 2 cores, even with 2 requests in flight (bench/results/speed.md); 0: one per core.
  int workers = 1;
  std::size_t queue_capacity = 32;
  std::size_t max_batch = 4;  // requests localized together
  dds::ScanLimits limits;
  // Confidence gate (reloc/server/gate.hpp): below either, STATUS_LOW_CONFIDENCE. A scene bundle's
  // calibrated gate replaces each value not given by the operator (*_given: from the command line).
  int min_inliers = 20;
  double min_inlier_ratio = 0.1;
  bool min_inliers_given = false, min_inlier_ratio_given = false;
  double heartbeat_s = 1.0;
  std::size_t duplicate_window = 1024;  // request ids remembered per robot (for duplicates)
  std::size_t max_robots = 1024;  // robots remembered; the least recently seen is forgotten
  // Continuous localization (issue #16): per-robot tracks for robots that send MotionHints.
  TrackTableParams tracks;
  // ROS 2 front: PointCloud2 in, PoseWithCovarianceStamped + DiagnosticArray out.
  std::vector<Ros2Robot> ros2_robots;
  std::vector<Ros2Discovery> ros2_discover;
  std::size_t ros2_max_robots = 64;  // discovery stops adding robots beyond this many
  std::string ros2_default_scene;  // for robots without one; empty: the only loaded scene
  std::string ros2_map_frame = "map";  // header.frame_id of poses; "{scene}" becomes the scene
  bool ros2_low_confidence_poses = false;  // also publish low_confidence poses (diagnostic says so)
  // Tracking of ROS 2 robots (issue #16): each robot's nav_msgs/Odometry on /NS/<this> (e.g.
  // "odom") goes with its clouds as the motion between them, and the fused pose is published on
  // /NS/reloc/tracked_pose. Empty: ROS 2 robots are served scan by scan.
  std::string ros2_odometry_topic;
  dds::OdometryModel ros2_odometry;  // the LiDAR in the odometry's child frame, the step sigmas
};

class Ros2Front;  // server/src/ros2_front.hpp

class Server {
 public:
  // The localizer holds the backbone (loaded once); scenes are loaded by start().
  Server(ServerOptions options, std::shared_ptr<Localizer> localizer);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Loads the initial scenes (a failing bundle is logged and skipped), then starts DDS, the
  // workers and the heartbeat. With no scene bundle to load it starts serving 0 scenes (requests
  // get unknown_scene until a ModelReady or a rescan loads one). Throws when bundles were found
  // but none of them loaded, or when DDS fails.
  void start();
  // Stops taking requests, answers what is queued, joins all threads. Idempotent.
  void stop();
  // Rescan scenes_dir and the listed bundles in the background (SIGHUP).
  void request_rescan();
  const std::string& server_id() const;
  // Replies sent with this status since start (internal ones counted even when unsendable).
  uint64_t replies_with(msg::ReplyStatus status) const;

 private:
  struct Impl;
  friend class Ros2Front;  // the ROS 2 front feeds Impl's intake
  std::unique_ptr<Impl> impl_;
};

struct UnreadableBundle {
  std::string path, error;
};
// Scene bundles found in a directory: regular *.safetensors files whose manifest kind is
// "scene" (backbones and unreadable files are skipped, the latter logged and, when `unreadable`
// is given, listed there), sorted by path.
std::vector<std::string> find_scene_bundles(const std::string& dir,
                                            std::vector<UnreadableBundle>* unreadable = nullptr);

}  // namespace reloc::server
