#pragma once
// Server internals shared by server.cpp (requests, workers, heartbeat) and reload.cpp (scenes).
#include <LocalizationPubSubTypes.h>
#include <TrainingPubSubTypes.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <thread>

#include "reloc/models/bundle.hpp"
#include "reloc/server/duplicate_filter.hpp"
#include "reloc/server/gate.hpp"
#include "reloc/server/server.hpp"
#include "reloc/server/stats.hpp"
#include "reloc/server/work_queue.hpp"

namespace reloc::server {

namespace fdds = eprosima::fastdds::dds;
using Clock = std::chrono::steady_clock;
// Message prefix of low_confidence replies whose solver found no pose at all (vs. a weak one).
inline constexpr const char* kNoPoseMessage = "no pose: ";
// Reload jobs waiting for the reloader thread; ModelReady events beyond are refused (counted).
inline constexpr std::size_t kMaxReloadJobs = 16;

struct Job {
  msg::ScanRequest request;
  Clock::time_point received;
  bool answered = false;  // a reply went out (a worker fault answers the others internal)
};

struct ReloadJob {
  std::string path;
  std::string expect_scene;  // non-empty for ModelReady: the bundle must be this scene
  // For ModelReady: the bundle's manifest must carry this version (none announced: refused), and
  // it must be newer than the version of that scene being served (no rollback over the network).
  std::string expect_version;
  std::string backbone_path;  // as the event announced it: checked only for bundles without a hash
  std::string expect_sha256;  // for ModelReady: the bundle's bytes must hash to this (none: refused)
  std::string reason;
  bool rescan = false;  // rescan the directory and the listed bundles instead
};

class Ros2Front;  // ros2_front.hpp

struct Server::Impl : fdds::DataReaderListener {
  ServerOptions opt;
  std::shared_ptr<Localizer> localizer;
  std::unique_ptr<dds::Participant> participant;
  fdds::DataWriter* reply_writer = nullptr;
  fdds::DataWriter* status_writer = nullptr;
  fdds::DataReader* request_reader = nullptr;
  fdds::DataReader* model_ready_reader = nullptr;
  fdds::DataReader* hint_reader = nullptr;  // MotionHints; null when tracking is unavailable
  fdds::DataWriter* track_writer = nullptr;  // TrackReplies
  std::unique_ptr<Ros2Front> ros2;  // when ROS 2 robots are configured

  FairQueue<Job> queue;
  DuplicateFilter duplicates;
  TrackTable tracks;
  ServerStats stats;
  std::vector<std::thread> workers;
  std::thread heartbeat, reloader;
  std::atomic<bool> running{false};
  std::atomic<bool> accepting{false};
  uint64_t heartbeat_seq = 0;
  std::string backbone_sha256;  // of opt.backbone_path, hashed once at start
  // Per scene, the confidence gates of its latest model versions (oldest first, at most 3): a reply
  // is judged by the gate of the version that computed it, also across a hot reload.
  mutable std::mutex gate_mutex;
  std::map<std::string, std::vector<std::pair<std::string, SceneGate>>> gates;
  void set_gate(const std::string& scene, const std::string& version, const SceneGate& gate);
  void forget_gate(const std::string& scene, const std::string& version);  // its load failed
  SceneGate gate_for(const std::string& scene, const std::string& version) const;  // unknown: opt's
  std::atomic<bool> warmed{false};

  // Reload state.
  std::mutex reload_mutex;
  std::condition_variable reload_cv;
  std::deque<ReloadJob> reload_jobs;
  std::map<std::string, std::pair<long long, uintmax_t>> attempted;  // path -> (mtime, size)
  std::atomic<uint64_t> reloads_total{0}, reload_failures{0};
  std::mutex error_mutex;
  std::string last_reload_error;

  Impl(ServerOptions o, std::shared_ptr<Localizer> l);
  ~Impl() override;

  // server.cpp
  void on_data_available(fdds::DataReader* reader) override;
  // `from_ros2`: built by the ROS 2 front (robot id "ros2:NS"); native requests may not use
  // that prefix, so their answers never land on a ROS 2 robot's topics.
  void intake(msg::ScanRequest& req, bool from_ros2 = false);
  void reply_now(const msg::ScanRequest& req, msg::ReplyStatus status, const std::string& message,
                 Clock::time_point received, bool native_only = false);
  // native_only: on the PoseReply topic even for a "ros2:" robot id (a native impostor's).
  void send_reply(msg::PoseReply& reply, Clock::time_point received, bool native_only = false);
  void enqueue(Job& job);  // fair share of the queue per robot
  void worker_loop();
  void process(std::vector<Job>& batch);
  // One localize call over the round's jobs; returns those deferred to the next round (a second
  // request of a robot whose track this round holds).
  std::vector<Job*> process_round(const std::vector<Job*>& round, Clock::time_point start);
  void on_motion_hint(const msg::MotionHint& hint);
  void send_track_reply(const Job& job, const TrackTable::Step& step, const TrackUpdate* update, uint32_t prior_kept,
                        double track_ms);
  msg::PoseReply reply_for(const Job& job, const LocalizeResult& result, Clock::time_point start) const;
  // A request whose processing threw: answered internal, counted even when that reply fails too.
  void answer_internal(Job& job, const std::string& why) noexcept;
  void heartbeat_loop();
  void publish_status();
  std::optional<float> scene_voxel(const std::string& scene) const;

  // reload.cpp
  int load_initial(std::size_t& found);  // bundles loaded; `found`: bundles tried
  void warm_up();
  void reloader_loop();
  bool enqueue_reload(ReloadJob job);  // false when kMaxReloadJobs are waiting
  void run_reload(const ReloadJob& job);
  void rescan();
  // Checks the bundle (a scene; the event's scene name; trained against this backbone), then
  // loads it. False when refused or broken (logged, counted); the previous model keeps serving.
  bool try_load(const std::string& path, const std::string& reason, const ReloadJob* event = nullptr);
  // Empty when a scene of this manifest may run on this server's backbone, else why not.
  std::string backbone_problem(const models::BundleManifest& m, const std::string& path, const ReloadJob* event) const;
  void on_model_ready(const msg::ModelReady& ev);
  void note_failure(const std::string& what);
};

}  // namespace reloc::server
