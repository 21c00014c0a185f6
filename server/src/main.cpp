// reloc_server: the localization service over DDS.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <csignal>
#include <filesystem>
#include <thread>
#include <pthread.h>

#include "reloc/io/log.hpp"
#include "reloc/io/tracker_options.hpp"
#include "reloc/server/server.hpp"

int main(int argc, char** argv) {
  CLI::App app{"ReLoc localization server: answers ScanRequests over DDS with poses"};
  reloc::server::ServerOptions opt;
  std::string log_level, device = "cpu";
  int torch_threads = 0, max_cells = -1;
  app.add_option("--backbone", opt.backbone_path,
                 "shared backbone bundle, loaded once (default: MODEL_ROOT/backbone.safetensors)")
      ->check(CLI::ExistingFile);
  app.add_option("--scenes", opt.scenes_dir,
                 "directory of scene bundles (*.safetensors); SIGHUP rescans it (none: start with 0 scenes)")
      ->check(CLI::ExistingDirectory);
  app.add_option("--scene-bundle", opt.scene_bundles, "scene bundle file (repeatable)")->check(CLI::ExistingFile);
  app.add_option("--model-root", opt.model_root,
                 "ModelReady bundles must lie under this directory (default: --scenes, else the "
                 "backbone's directory)")
      ->check(CLI::ExistingDirectory);
  app.add_option("--server-id", opt.server_id, "id in replies and heartbeats (default host-pid)");
  app.add_option("--workers", opt.workers,
                 "worker threads (0 = one per core; torch threads default to cores / workers)")
      ->capture_default_str();
  app.add_option("--queue", opt.queue_capacity, "queued requests before 'overloaded' replies")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--max-batch", opt.max_batch, "requests that arrived together localized in one pass")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--max-robots", opt.max_robots,
                 "robots whose request ids are remembered (duplicates); the least recently seen is forgotten")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--duplicate-window", opt.duplicate_window, "request ids remembered per robot")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--max-points", opt.limits.max_points, "reject scans with more points")->capture_default_str();
  app.add_option("--min-points", opt.limits.min_points, "reject scans with fewer points")->capture_default_str();
  app.add_option("--max-coordinate", opt.limits.max_abs_coordinate, "reject coordinates beyond this many metres")
      ->capture_default_str();
  // The confidence gate: a scene bundle's calibrated gate (`reloc_model set-gate`) applies unless given here.
  auto* min_inliers = app.add_option("--min-inliers", opt.min_inliers,
                                     "below: low_confidence; given, it overrides every scene bundle's calibrated "
                                     "gate (default: the bundle's gate, else this)")
                          ->capture_default_str();
  auto* min_ratio = app.add_option("--min-inlier-ratio", opt.min_inlier_ratio,
                                   "below: low_confidence; given, it overrides every scene bundle's calibrated "
                                   "gate (default: the bundle's gate, else this)")
                        ->capture_default_str();
  app.add_option("--heartbeat", opt.heartbeat_s, "status heartbeat period (s)")->capture_default_str();
  app.add_option("--device", device, "cpu or cuda")->capture_default_str();
  app.add_option("--torch-threads", torch_threads, "torch threads per worker (0 = cores / workers)")
      ->capture_default_str();
  app.add_option("--max-cells", max_cells,
                 "stride-8 cells per scan through the LFE/regressor (-1 = the profile's, 0 = all)")
      ->capture_default_str()
      ->check(CLI::Range(-1, 10000000));
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error (default $RELOC_LOG_LEVEL or info)");
  std::vector<std::string> ros2_robots;
  app.add_option("--ros2-robot", ros2_robots,
                 "serve a ROS 2 robot: NS or NS=SCENE (repeatable): sensor_msgs/PointCloud2 on /NS/points -> "
                 "geometry_msgs/PoseWithCovarianceStamped on /NS/reloc/pose, diagnostics on /diagnostics");
  std::vector<std::string> ros2_discover;
  app.add_option("--ros2-discover", ros2_discover,
                 "serve every ROS 2 robot whose PointCloud2 topic matches PATTERN or PATTERN=SCENE (repeatable), "
                 "e.g. '/*/points' ('*' one namespace token, '**' one or more): its namespace NS is the topic "
                 "without the last token, poses on /NS/reloc/pose");
  app.add_option("--ros2-max-robots", opt.ros2_max_robots, "robots discovery may add")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--ros2-scene", opt.ros2_default_scene,
                 "scene of ROS 2 robots given without one (default: the only loaded scene)");
  app.add_option("--ros2-map-frame", opt.ros2_map_frame,
                 "header.frame_id of ROS 2 poses; {scene} is replaced by the scene name")
      ->capture_default_str();
  app.add_flag("--ros2-low-confidence-poses", opt.ros2_low_confidence_poses,
               "also publish low_confidence poses to ROS 2 robots (their diagnostic is WARN)");
  app.add_option("--ros2-odometry", opt.ros2_odometry_topic,
                 "track ROS 2 robots: their nav_msgs/Odometry on /NS/NAME (e.g. odom) goes with each cloud, the fused "
                 "pose is published on /NS/reloc/tracked_pose (default: served scan by scan)");
  std::string ros2_lidar_in_base;
  app.add_option("--ros2-lidar-in-base", ros2_lidar_in_base,
                 "--ros2-odometry: the LiDAR in the odometry's child frame, x,y,z,roll,pitch,yaw (m, rad)");
  app.add_option("--ros2-odometry-sigma", opt.ros2_odometry.sigma_t_per_m,
                 "--ros2-odometry: translation sigma per metre travelled")
      ->capture_default_str();
  app.add_option("--ros2-odometry-rot-sigma", opt.ros2_odometry.sigma_r_per_rad,
                 "--ros2-odometry: rotation sigma per radian turned")
      ->capture_default_str();
  app.add_option("--max-tracks", opt.tracks.max_robots, "robot tracks kept (robots that send motion hints)")
      ->capture_default_str();
  app.add_option("--track-idle", opt.tracks.max_idle_s, "a robot's track expires after this long without a scan (s)")
      ->capture_default_str();
  app.add_option("--hint-wait", opt.tracks.hint_wait_s,
                 "how long a tracked robot's scan waits for its motion hint before it is served alone (s)")
      ->capture_default_str();
  reloc::add_tracker_options(app, opt.tracks.tracker);
  reloc::dds::add_dds_options(app, opt.dds);
  CLI11_PARSE(app, argc, argv);
  opt.min_inliers_given = min_inliers->count() > 0;
  opt.min_inlier_ratio_given = min_ratio->count() > 0;
  // "NAME" or "NAME=SCENE"
  const auto split_scene = [](const std::string& arg) {
    const auto eq = arg.find('=');
    return std::make_pair(arg.substr(0, eq), eq == std::string::npos ? std::string() : arg.substr(eq + 1));
  };
  for (const std::string& r : ros2_robots) {
    auto [ns, scene] = split_scene(r);
    opt.ros2_robots.push_back({ns, scene});
  }
  for (const std::string& d : ros2_discover) {
    auto [pattern, scene] = split_scene(d);
    opt.ros2_discover.push_back({pattern, scene});
  }
  reloc::setup_logging(log_level, "reloc_server");
  if (!ros2_lidar_in_base.empty()) {
    if (opt.ros2_odometry_topic.empty()) {
      spdlog::error("--ros2-lidar-in-base is for --ros2-odometry");
      return 2;
    }
    try {
      opt.ros2_odometry.T_base_lidar = reloc::dds::parse_extrinsic(ros2_lidar_in_base);
    } catch (const std::exception& e) {
      spdlog::error("--ros2-lidar-in-base: {}", e.what());
      return 2;
    }
  }
  // The backbone is the server's identity (every scene it serves was trained against it), so it is
  // fixed at start: a server never takes one from the network. Scenes may come later.
  if (opt.backbone_path.empty() && !opt.model_root.empty() &&
      std::filesystem::is_regular_file(std::filesystem::path(opt.model_root) / "backbone.safetensors"))
    opt.backbone_path = (std::filesystem::path(opt.model_root) / "backbone.safetensors").string();
  if (opt.backbone_path.empty()) {
    spdlog::error(
        "no backbone: give --backbone FILE or put backbone.safetensors into --model-root DIR (from "
        "`reloc_trainer run --stage 0`, or a shipped models/pretrained/backbone-<profile>.safetensors); "
        "scene bundles may come later, the backbone they are trained against must be there at start");
    return 2;
  }

  // Signals are taken synchronously by sigwait on this thread; every thread started later
  // (workers, DDS, torch) inherits the block.
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGINT);
  sigaddset(&sigs, SIGTERM);
  sigaddset(&sigs, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &sigs, nullptr);

  try {
    const int cores = std::max(1u, std::thread::hardware_concurrency());
    const int workers = opt.workers > 0 ? opt.workers : cores;
    reloc::LocalizerOptions lo;
    lo.device = device;
    lo.threads = torch_threads > 0 ? torch_threads : std::max(1, cores / workers);
    lo.max_cells = max_cells;
    std::shared_ptr<reloc::Localizer> localizer = reloc::Localizer::open(opt.backbone_path, lo);
    spdlog::info("backbone {} loaded ({} bytes)", opt.backbone_path, localizer->backbone_bytes());
    reloc::server::Server server(opt, localizer);
    server.start();
    for (;;) {
      int sig = 0;
      if (sigwait(&sigs, &sig) != 0) continue;
      if (sig == SIGHUP) {
        spdlog::info("SIGHUP: rescanning scenes");
        server.request_rescan();
        continue;
      }
      spdlog::info("signal {}: shutting down", sig);
      break;
    }
    server.stop();
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
