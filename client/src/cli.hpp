#pragma once
// Shared pieces of the reloc_client subcommands.
#include <CLI/CLI.hpp>

#include <fstream>
#include <future>
#include <map>
#include <string>

#include "reloc/client/client.hpp"
#include "reloc/client/odometry_topic.hpp"
#include "reloc/io/results_csv.hpp"

namespace reloc::client::cli {

struct CommonOptions {
  ClientOptions client;
  std::string scene;
  bool raw = false;
  float voxel_size = 0;
  double wait_server_s = 30;
  std::string out_csv;
};

void add_common_options(CLI::App& cmd, CommonOptions& o);
// Starts the client and waits for a server declaring the scene; throws with a clear message.
std::unique_ptr<Client> connect(const CommonOptions& o);
ResultRow to_row(const ClientResult& r, const std::string& sequence, int index, double timestamp);

// Tracked runs (replay --odometry, live --odometry-topic): the track's fused pose in place of the
// scan's (what --out then holds, as reloc_localize --track writes it): "ok" whenever the track has a
// pose; and the per-scan track CSV (--track-out; no file for an empty path).
void use_track_pose(const ClientResult& r, ResultRow& row);
class TrackCsv {
 public:
  explicit TrackCsv(const std::string& path);
  void write(const ClientResult& r, std::size_t index, double time);

 private:
  std::ofstream out_;
};

// Per-status counts printed at the end and as a machine-readable `summary:` JSON line.
struct Summary {
  std::map<std::string, int> statuses;
  std::map<std::string, int> servers;  // replies per answering server_id
  int requests = 0;
  double latency_sum = 0;
  void add(const ClientResult& r);
  void print(const Client& client, double wall_s) const;
};

// Tracked replay (issue #16): the sequence's odometry.txt goes with each scan as a MotionHint.
struct ReplayTracking {
  bool odometry = false;
  std::string track_csv;  // per scan: the server's track state and fused pose
};
int run_replay(const CommonOptions& o, const std::string& dataset, const std::string& sequence,
               const std::string& format, double rate, int max_in_flight, int limit, bool progress,
               const ReplayTracking& tracking = {});
int run_once(const CommonOptions& o, const std::string& file, const std::string& format);
// reloc_client status: waits for live heartbeats (health checks, scripts); status.cpp.
struct StatusOptions {
  dds::DdsConfig dds;
  std::string server_id, server_prefix, scene;
  double timeout_s = 5;
  bool json = false;
};
CLI::App* add_status_command(CLI::App& app, StatusOptions& o);
int run_status(const StatusOptions& o);

// live --odometry-topic: the robot's nav_msgs/Odometry goes with each revolution as a MotionHint.
struct LiveTracking {
  OdometryTopicOptions odometry;  // odometry.topic empty: untracked
  std::optional<ScanPose> initial_pose;  // sent with the first revolution (an operator's estimate)
  std::string track_csv;
};
int run_live(const CommonOptions& o, int port, const std::string& pcap, const std::string& model, int max_in_flight,
             const LiveTracking& tracking = {});

}  // namespace reloc::client::cli
