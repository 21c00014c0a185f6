#pragma once
// Async localization client over DDS (no libtorch): localize(scan) -> future<ClientResult>.
// Replies are routed to this robot only (ContentFilteredTopic on robot_id); a request with no
// reply is re-sent when a new server matches (server restart) or after retry_interval_s.
#include <Localization.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "reloc/client/server_directory.hpp"
#include "reloc/core/point_cloud.hpp"
#include "reloc/dds/participant.hpp"
#include "reloc/core/localize_result.hpp"
#include "reloc/core/pose_tracker.hpp"

namespace reloc::client {

struct ClientOptions {
  dds::DdsConfig dds;
  std::string robot_id = "robot";
  double timeout_s = 10.0;  // a request with no reply by then resolves as "timeout"
  double retry_interval_s = 2.0;  // re-send a still unanswered request this often
  int max_retries = 3;  // timed re-sends per request (a newly matched server always gets the pending ones)
  double server_timeout_s = 3.0;  // no heartbeat for this long: server gone, requests fail over
  // A tracked request's PoseReply waits this long for its TrackReply (written just before it).
  double track_grace_s = 0.5;
};

struct ScanOptions {
  bool raw = false;  // send raw points instead of voxelizing
  float voxel_size = 0.f;  // > 0 overrides the voxel size the server declares for the scene
  bool with_intensity = false;  // raw layout only
  double stamp = 0;  // sensor time (s)
  std::string frame_id = "lidar";
  // Continuous localization (issue #16). With `track` set (or either field below given) a
  // MotionHint goes with the request and the result carries the server's TrackReply.
  bool track = false;
  // T_prev_curr since this client's previous tracked request, with its covariance. None on a
  // tracked request: the track starts again from this scan.
  std::optional<OdometryStep> motion;
  std::optional<ScanPose> initial_pose;  // the robot's own T_world_lidar now (e.g. an operator's)
};

struct ClientResult {
  std::string status;  // reply status name, or "timeout" / "send_failed"
  bool replied = false;
  msg::ReplyStatus code = msg::STATUS_INTERNAL;
  std::string message;
  uint64_t request_id = 0;
  LocalizeResult result;  // pose, counts, timings, scene, model version (valid when replied)
  std::string server_id;
  std::string robot_id;  // as received in the reply (must be ours)
  double latency_ms = 0;  // send -> reply, client clock
  int attempts = 0;  // sends of this request (1 + retries)
  // A tracked request's TrackReply (state, fused pose); none when untracked, refused before it was
  // localized (overloaded, duplicate), or when the server runs without tracking.
  std::optional<msg::TrackReply> track;
  bool ok() const { return replied && code == msg::STATUS_OK; }
};

struct SceneDeclaration {
  std::string scene, version, server_id;
  float voxel_size = 0;
  uint32_t max_points = 0;
};

class Client {
 public:
  explicit Client(ClientOptions options);
  ~Client();
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  // Waits until a server heartbeat lists the scene; nullopt on timeout.
  std::optional<SceneDeclaration> wait_for_scene(const std::string& scene, double timeout_s);
  // Waits until at least one server's request reader is matched.
  bool wait_for_server(double timeout_s);
  std::optional<msg::ServerStatus> latest_status() const;

  // Voxelizes (at the scene's declared voxel size, unless raw / overridden) and sends.
  // Throws std::runtime_error when voxelizing is requested and no server declared the scene.
  std::future<ClientResult> localize(const PointCloud& scan, const std::string& scene, const ScanOptions& options = {});
  // Sends a request as given except robot_id and request_id (set here); for tools and tests.
  std::future<ClientResult> send(msg::ScanRequest request);

  const std::string& robot_id() const;
  // Diagnostics: replies that arrived for another robot (must stay 0) and for unknown ids.
  uint64_t foreign_replies() const;
  uint64_t unmatched_replies() const;
  bool content_filtered() const;  // false: the fallback reader-side filter is in use
  uint64_t failovers() const;  // requests re-addressed because their server went away
  std::vector<ServerEntry> servers() const;  // the server directory (heartbeats seen)

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace reloc::client
