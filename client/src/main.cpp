// reloc_client: replay a dataset, localize one file, or localize a live Velodyne stream.
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <cmath>
#include <iomanip>

#include "cli.hpp"
#include "reloc/dds/motion.hpp"
#include "reloc/io/log.hpp"

namespace reloc::client::cli {

void add_common_options(CLI::App& cmd, CommonOptions& o) {
  cmd.add_option("--scene", o.scene, "scene (mapped area) to localize in")->required();
  cmd.add_option("--robot-id", o.client.robot_id, "robot id (replies are routed by it)")->capture_default_str();
  cmd.add_option("--timeout", o.client.timeout_s, "seconds before a request counts as 'timeout'")
      ->capture_default_str();
  cmd.add_option("--retry-interval", o.client.retry_interval_s, "re-send an unanswered request after (s)")
      ->capture_default_str();
  cmd.add_option("--max-retries", o.client.max_retries, "re-sends per request")->capture_default_str();
  cmd.add_option("--server-timeout", o.client.server_timeout_s,
                 "no heartbeat for this long (s): the server is gone, fail over")
      ->capture_default_str();
  cmd.add_flag("--raw", o.raw, "send raw points (default: voxelize at the scene's declared voxel size)");
  cmd.add_option("--voxel-size", o.voxel_size, "voxelize at this size instead of the declared one");
  cmd.add_option("--wait-server", o.wait_server_s, "seconds to wait for a server declaring the scene")
      ->capture_default_str();
  cmd.add_option("--out", o.out_csv, "results CSV (appended row by row; reloc_eval reads it)");
  dds::add_dds_options(cmd, o.client.dds);
}

std::unique_ptr<Client> connect(const CommonOptions& o) {
  auto client = std::make_unique<Client>(o.client);
  auto decl = client->wait_for_scene(o.scene, o.wait_server_s);
  if (!decl)
    throw std::runtime_error("no server on domain " + std::to_string(o.client.dds.domain) + " declared scene '" +
                             o.scene + "' within " + std::to_string(o.wait_server_s) + " s");
  if (!client->wait_for_server(o.wait_server_s))
    throw std::runtime_error("server " + decl->server_id + " seen but its request reader never matched");
  spdlog::info("server {} serves '{}' version {} (voxel {} m)", decl->server_id, decl->scene, decl->version,
               decl->voxel_size);
  return client;
}

ResultRow to_row(const ClientResult& r, const std::string& sequence, int index, double timestamp) {
  ResultRow row;
  row.sequence = sequence;
  row.index = index;
  row.timestamp = timestamp;
  row.status = r.status;
  if (r.replied && (r.code == msg::STATUS_OK || r.code == msg::STATUS_LOW_CONFIDENCE)) {
    row.t = r.result.solve.T_world_lidar.translation();
    row.q = Eigen::Quaterniond(r.result.solve.T_world_lidar.rotation());
  }
  row.inliers = r.result.solve.num_inliers;
  row.correspondences = r.result.num_correspondences;
  row.inlier_ratio = r.result.solve.inlier_ratio;
  row.latency_ms = r.latency_ms;
  return row;
}

void use_track_pose(const ClientResult& r, ResultRow& row) {
  if (!r.track) return;
  const auto state = r.track->state();
  if (state == msg::TRACK_NONE || state == msg::TRACK_BAD_HINT) {
    row.t = Eigen::Vector3d::Constant(std::nan(""));
    row.q = Eigen::Quaterniond(std::nan(""), 0, 0, 0);
    if (r.ok()) row.status = "low_confidence";
    return;
  }
  const ScanPose fused = dds::track_reply_pose(*r.track);
  row.t = fused.T_world_lidar.translation();
  row.q = Eigen::Quaterniond(fused.T_world_lidar.linear());
  row.status = "ok";
}

TrackCsv::TrackCsv(const std::string& path) {
  if (path.empty()) return;
  out_.open(path, std::ios::trunc);
  if (!out_) throw std::runtime_error("cannot write " + path);
  out_ << "index,timestamp,status,state,x,y,z,qx,qy,qz,qw,scan_used,scan_rejected,motion_used,mahalanobis2,"
          "prior_kept,track_ms\n";
}

void TrackCsv::write(const ClientResult& r, std::size_t index, double time) {
  if (!out_.is_open()) return;
  std::ofstream& out = out_;
  out << index << ',' << std::fixed << std::setprecision(6) << time << ',' << r.status << ',';
  if (!r.track) {
    out << "untracked,nan,nan,nan,nan,nan,nan,nan,0,0,0,nan,0,nan\n";
    return;
  }
  const msg::TrackReply& t = *r.track;
  out << dds::track_status_name(t.state()) << ',';
  for (double v : t.position()) out << v << ',';
  for (double v : t.orientation()) out << v << ',';
  out << t.scan_used() << ',' << t.scan_rejected() << ',' << t.motion_used() << ',' << t.mahalanobis2() << ','
      << t.num_prior_kept() << ',' << t.track_ms() << '\n';
}

void Summary::add(const ClientResult& r) {
  ++statuses[r.status];
  if (r.replied) ++servers[r.server_id];
  ++requests;
  latency_sum += r.latency_ms;
}

void Summary::print(const Client& client, double wall_s) const {
  nlohmann::json j;
  j["robot_id"] = client.robot_id();
  j["requests"] = requests;
  j["statuses"] = statuses;
  j["foreign_replies"] = client.foreign_replies();
  j["unmatched_replies"] = client.unmatched_replies();
  j["content_filtered"] = client.content_filtered();
  j["servers"] = servers;
  j["failovers"] = client.failovers();
  j["mean_latency_ms"] = requests ? latency_sum / requests : 0.0;
  j["wall_s"] = wall_s;
  j["hz"] = wall_s > 0 ? requests / wall_s : 0.0;
  std::string counts;
  for (const auto& [s, n] : statuses) counts += " " + s + "=" + std::to_string(n);
  spdlog::info("{} request(s) in {:.1f} s ({:.1f} Hz):{}", requests, wall_s, wall_s > 0 ? requests / wall_s : 0.0,
               counts);
  std::printf("summary: %s\n", j.dump().c_str());
  std::fflush(stdout);
}

}  // namespace reloc::client::cli

int main(int argc, char** argv) {
  using namespace reloc::client::cli;
  CLI::App app{"ReLoc localization client"};
  app.require_subcommand(1);
  std::string log_level;
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error");

  CommonOptions replay_o, once_o, live_o;
  std::string dataset, sequence, format = "native", once_file, once_format, pcap, model = "auto";
  double rate = 10;
  int in_flight = 4, limit = 0, port = 0, live_in_flight = 2;
  bool no_progress = false;

  auto* replay = app.add_subcommand("replay", "replay a recorded sequence and write a results CSV");
  replay->add_option("dataset", dataset, "dataset root (dataset.json), a sequence dir, or a dir of files")
      ->required()
      ->check(CLI::ExistingDirectory);
  replay->add_option("--sequence", sequence, "sequence name (default: the first test sequence)");
  replay->add_option("--format", format, "native | kitti | pcd | nclt | oxford")->capture_default_str();
  replay->add_option("--rate", rate, "scans per second; 0 = as fast as the server answers")->capture_default_str();
  replay
      ->add_option("--max-in-flight", in_flight,
                   "requests outstanding at a time, at any rate (1: one round trip per scan)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  replay->add_option("--limit", limit, "replay only the first N scans (0 = all)");
  replay->add_flag("--no-progress", no_progress, "no progress bar");
  ReplayTracking replay_track;
  replay->add_flag("--odometry", replay_track.odometry,
                   "tracked: send the sequence's odometry.txt with each scan; --out then holds the fused poses");
  replay->add_option("--track-out", replay_track.track_csv, "--odometry: per-scan track state CSV");
  add_common_options(*replay, replay_o);

  auto* once = app.add_subcommand("once", "localize one scan file and print the pose");
  once->add_option("file", once_file, "scan (.bin KITTI, .pcd, .ply)")->required()->check(CLI::ExistingFile);
  once->add_option("--format", once_format, "kitti | pcd | ply | nclt | oxford (default: by extension)");
  add_common_options(*once, once_o);

  auto* live = app.add_subcommand("live", "localize each revolution of a Velodyne VLP-16/HDL-32E stream");
  live->add_option("--velodyne-port", port, "UDP port of the data packets (usually 2368)");
  live->add_option("--pcap", pcap, "read the packets from a pcap capture instead")->check(CLI::ExistingFile);
  live->add_option("--model", model, "auto | vlp16 | hdl32e (auto: from the factory byte)")->capture_default_str();
  live->add_option("--max-in-flight", live_in_flight, "revolutions outstanding; more are dropped")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  LiveTracking live_track;
  std::string lidar_in_base;
  live->add_option("--odometry-topic", live_track.odometry.topic,
                   "tracked: the robot's ROS 2 nav_msgs/Odometry topic (e.g. /robot1/odom), sent with each revolution");
  live->add_option("--lidar-in-base", lidar_in_base,
                   "--odometry-topic: the LiDAR in the odometry's child frame, x,y,z,roll,pitch,yaw (m, rad)");
  live->add_option("--odometry-sigma", live_track.odometry.sigma_t_per_m,
                   "--odometry-topic: 1-sigma translation error per metre travelled")
      ->capture_default_str();
  live->add_option("--odometry-rot-sigma", live_track.odometry.sigma_r_per_m,
                   "--odometry-topic: 1-sigma rotation error per metre travelled (rad)")
      ->capture_default_str();
  live->add_option("--track-out", live_track.track_csv, "--odometry-topic: per-revolution track state CSV");
  std::string initial_pose;
  double initial_sigma_t = 1.0, initial_sigma_r = 0.1;
  live->add_option("--initial-pose", initial_pose,
                   "--odometry-topic: T_world_lidar at the first revolution, x,y,z,roll,pitch,yaw (m, rad)");
  live->add_option("--initial-sigma", initial_sigma_t, "--initial-pose: its 1-sigma position error (m)")
      ->capture_default_str();
  live->add_option("--initial-rot-sigma", initial_sigma_r, "--initial-pose: its 1-sigma rotation error (rad)")
      ->capture_default_str();
  add_common_options(*live, live_o);

  StatusOptions status_o;
  auto* status = add_status_command(app, status_o);

  CLI11_PARSE(app, argc, argv);
  reloc::setup_logging(log_level, "reloc_client");
  try {
    if (*replay)
      return run_replay(replay_o, dataset, sequence, format, rate, in_flight, limit, !no_progress, replay_track);
    if (*once) return run_once(once_o, once_file, once_format);
    if (*status) return run_status(status_o);
    if (*live) {
      if ((port > 0) == !pcap.empty()) {
        spdlog::error("live: give exactly one of --velodyne-port and --pcap");
        return 2;
      }
      if (!live_track.odometry.topic.empty() && !pcap.empty()) {
        spdlog::error(
            "live: --odometry-topic needs --velodyne-port (odometry is timed as it arrives; a pcap has no "
            "odometry to match)");
        return 2;
      }
      if (!lidar_in_base.empty()) live_track.odometry.T_base_lidar = reloc::dds::parse_extrinsic(lidar_in_base);
      if (!initial_pose.empty()) {
        if (live_track.odometry.topic.empty()) {
          spdlog::error("live: --initial-pose needs --odometry-topic (a pose to track from)");
          return 2;
        }
        if (!(initial_sigma_t > 0) || !(initial_sigma_r > 0)) {
          spdlog::error("live: --initial-sigma and --initial-rot-sigma must be > 0");
          return 2;
        }
        reloc::ScanPose p;
        p.T_world_lidar = reloc::dds::parse_extrinsic(initial_pose);
        reloc::Vector6d d;
        d << initial_sigma_r, initial_sigma_r, initial_sigma_r, initial_sigma_t, initial_sigma_t, initial_sigma_t;
        p.covariance = d.cwiseProduct(d).asDiagonal();
        live_track.initial_pose = p;
      }
      return run_live(live_o, port, pcap, model, live_in_flight, live_track);
    }
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 2;
}
