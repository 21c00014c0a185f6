// reloc_client replay / once.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <deque>
#include <filesystem>
#include <thread>

#include "cli.hpp"
#include "reloc/io/dataset.hpp"
#include "reloc/io/progress.hpp"
#include "reloc/io/text_parse.hpp"

namespace reloc::client::cli {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

struct ScanList {
  std::string name;
  std::vector<std::string> paths;
  std::vector<double> times;
  std::vector<OdometryStep> odometry;  // native sequences with odometry.txt
  CloudFormat format = CloudFormat::kKittiBin;
};

// A directory of raw files (PCD, NCLT, Oxford): sorted by name; a numeric stem is a timestamp
// in microseconds (NCLT utime, Oxford ns/us), else 10 Hz is assumed.
ScanList list_files(const std::string& dir, const std::string& format) {
  ScanList s;
  s.format = parse_cloud_format(format);
  std::string root = dir;
  for (const char* sub : {"velodyne_sync", "velodyne_left", "velodyne"})
    if (fs::is_directory(fs::path(dir) / sub)) root = (fs::path(dir) / sub).string();
  const std::string ext = s.format == CloudFormat::kPcd ? ".pcd" : s.format == CloudFormat::kPly ? ".ply" : ".bin";
  for (const auto& e : fs::directory_iterator(root))
    if (e.is_regular_file() && e.path().extension() == ext) s.paths.push_back(e.path().string());
  std::sort(s.paths.begin(), s.paths.end());
  for (std::size_t i = 0; i < s.paths.size(); ++i) {
    const std::string stem = fs::path(s.paths[i]).stem().string();
    double t = static_cast<double>(i) * 0.1;
    if (!stem.empty() && stem.size() >= 13 && std::all_of(stem.begin(), stem.end(), ::isdigit))
      t = parse_double(stem, s.paths[i], 0, "a time stamp (file name)") * (stem.size() >= 19 ? 1e-9 : 1e-6);
    s.times.push_back(t);
  }
  s.name = fs::path(dir).filename().string();
  return s;
}

ScanList list_native(const std::string& dir, const std::string& sequence) {
  ScanList s;
  Sequence seq;
  if (fs::exists(fs::path(dir) / "dataset.json")) {
    Dataset ds = load_dataset(dir);
    if (!sequence.empty()) {
      seq = ds.sequence(sequence);
    } else {
      auto tests = ds.with_role("test");
      if (tests.empty() && ds.sequences.empty()) throw std::runtime_error(dir + ": no sequences");
      seq = tests.empty() ? ds.sequences.front() : *tests.front();
    }
  } else {
    seq = load_native_sequence(dir, fs::path(dir).filename().string(), "test");
  }
  s.name = seq.name;
  s.paths = seq.scan_paths;
  s.times = seq.times;
  s.odometry = seq.odometry;
  s.format = seq.format;
  return s;
}

}  // namespace

int run_replay(const CommonOptions& o, const std::string& dataset, const std::string& sequence,
               const std::string& format, double rate, int max_in_flight, int limit, bool progress,
               const ReplayTracking& tracking) {
  ScanList scans =
      (format == "native" || format == "kitti") ? list_native(dataset, sequence) : list_files(dataset, format);
  if (scans.paths.empty()) throw std::runtime_error(dataset + ": no scans found");
  if (tracking.odometry && scans.odometry.size() != scans.paths.size())
    throw std::runtime_error("--odometry: sequence '" + scans.name +
                             "' has no odometry.txt (reloc_sim odometry --dataset DIR adds it)");
  TrackCsv track_out(tracking.track_csv);
  const std::size_t n = limit > 0 ? std::min<std::size_t>(limit, scans.paths.size()) : scans.paths.size();
  if (!o.out_csv.empty() && fs::exists(o.out_csv)) fs::remove(o.out_csv);  // a fresh run
  auto client = connect(o);
  spdlog::info("replaying {} scan(s) of '{}' at {}", n, scans.name,
               rate > 0 ? std::to_string(rate) + " Hz" : std::string("reply speed"));

  ScanOptions so;
  so.raw = o.raw;
  so.voxel_size = o.voxel_size;
  struct InFlight {
    std::size_t index;
    std::future<ClientResult> fut;
  };
  std::deque<InFlight> flight;
  Summary summary;
  ProgressBar bar("replay " + scans.name, static_cast<long>(n), progress);
  // Rows are written in scan order as the oldest request resolves.
  auto finish_front = [&] {
    InFlight f = std::move(flight.front());
    flight.pop_front();
    ClientResult r = f.fut.get();
    summary.add(r);
    if (!o.out_csv.empty()) {
      ResultRow row = to_row(r, scans.name, static_cast<int>(f.index), scans.times.at(f.index));
      if (tracking.odometry) use_track_pose(r, row);
      append_result_row(o.out_csv, row);
    }
    track_out.write(r, f.index, scans.times.at(f.index));
    bar.update(static_cast<long>(summary.requests), r.status);
  };
  const auto t0 = Clock::now();
  for (std::size_t i = 0; i < n; ++i) {
    if (rate > 0)
      std::this_thread::sleep_until(
          t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(i / rate)));
    // Up to max_in_flight requests outstanding at any rate, --rate 0 included: the robot's rate is
    // then bounded by the server's throughput, not by one round trip (issue #15).
    while (!flight.empty() && (flight.size() >= static_cast<std::size_t>(max_in_flight) ||
                               flight.front().fut.wait_for(std::chrono::seconds(0)) == std::future_status::ready))
      finish_front();
    PointCloud cloud = read_cloud(scans.paths[i], scans.format);
    so.stamp = scans.times.at(i);
    if (tracking.odometry) {
      so.track = true;
      so.motion = scans.odometry[i];  // since scan i-1 (the client drops it on the first)
    }
    flight.push_back({i, client->localize(cloud, o.scene, so)});
  }
  while (!flight.empty()) finish_front();
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
  bar.finish();
  summary.print(*client, wall);
  return 0;
}

int run_once(const CommonOptions& o, const std::string& file, const std::string& format) {
  PointCloud cloud = format.empty() ? read_cloud(file) : read_cloud(file, parse_cloud_format(format));
  auto client = connect(o);
  ScanOptions so;
  so.raw = o.raw;
  so.voxel_size = o.voxel_size;
  ClientResult r = client->localize(cloud, o.scene, so).get();
  if (!o.out_csv.empty()) append_result_row(o.out_csv, to_row(r, fs::path(file).stem().string(), 0, 0));
  const auto& T = r.result.solve.T_world_lidar;
  const Eigen::Quaterniond q(T.rotation());
  std::printf("status: %s%s%s\n", r.status.c_str(), r.message.empty() ? "" : " - ", r.message.c_str());
  if (r.replied && (r.code == msg::STATUS_OK || r.code == msg::STATUS_LOW_CONFIDENCE)) {
    std::printf("position: %.4f %.4f %.4f\n", T.translation().x(), T.translation().y(), T.translation().z());
    std::printf("orientation (xyzw): %.6f %.6f %.6f %.6f\n", q.x(), q.y(), q.z(), q.w());
    std::printf("inliers: %d / %d (ratio %.3f)\n", r.result.solve.num_inliers, r.result.num_correspondences,
                r.result.solve.inlier_ratio);
    std::printf("model: %s %s on %s, latency %.1f ms (server %.1f ms)\n", r.result.scene.c_str(),
                r.result.model_version.c_str(), r.server_id.c_str(), r.latency_ms, r.result.timings.total_ms);
  }
  return r.ok() ? 0 : (r.replied ? 3 : 4);
}

}  // namespace reloc::client::cli
