#pragma once
// Hand-made datasets and results for the eval tests.
#include <filesystem>
#include <string>
#include <vector>

#include "reloc/io/dataset.hpp"
#include "reloc/io/results_csv.hpp"

namespace reloc::eval::testing {

// Straight trajectory along x: pose i at (i, 0, 0), identity rotation.
inline Sequence straight_sequence(const std::string& name, int n) {
  Sequence s;
  s.name = name;
  s.role = "test";
  for (int i = 0; i < n; ++i) {
    s.scan_paths.push_back(name + "/velodyne/" + std::to_string(i) + ".bin");
    s.T_world_lidar.push_back(make_pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(i, 0, 0)));
    s.times.push_back(0.1 * i);
  }
  return s;
}

// Result for GT pose (index, 0, 0) offset by dx metres along x and yaw_deg about z.
inline ResultRow result(const std::string& seq, int index, double dx, double yaw_deg, const std::string& status = "ok",
                        double latency = 10) {
  ResultRow r;
  r.sequence = seq;
  r.index = index;
  r.status = status;
  r.t = Eigen::Vector3d(index + dx, 0, 0);
  r.q = Eigen::Quaterniond(Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()));
  r.latency_ms = latency;
  return r;
}

// A fresh empty directory under the system temp dir.
inline std::string temp_dir(const std::string& name) {
  const auto d =
      std::filesystem::temp_directory_path() / ("reloc_eval_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d.string();
}

}  // namespace reloc::eval::testing

#include "reloc/io/cloud_io.hpp"

namespace reloc::eval::testing {

// Writes ROOT/dataset.json and ROOT/<name>/{velodyne,labels,poses.txt,times.txt} with one scan per
// pose, every scan the given cloud/labels.
inline void write_native_dataset(const std::string& root, const std::string& name,
                                 const std::vector<Pose, Eigen::aligned_allocator<Pose>>& poses,
                                 const PointCloud& cloud, const std::vector<PointLabel>& labels) {
  namespace fs = std::filesystem;
  const fs::path seq = fs::path(root) / name;
  fs::create_directories(seq / "velodyne");
  fs::create_directories(seq / "labels");
  std::vector<double> times;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    char stem[32];
    std::snprintf(stem, sizeof(stem), "%06zu", i);
    write_kitti_bin((seq / "velodyne" / (std::string(stem) + ".bin")).string(), cloud);
    write_labels((seq / "labels" / (std::string(stem) + ".label")).string(), labels);
    times.push_back(0.1 * double(i));
  }
  write_kitti_poses((seq / "poses.txt").string(), poses);
  write_times((seq / "times.txt").string(), times);
  nlohmann::json m;
  m["name"] = "tiny";
  m["sequences"] = nlohmann::json::array({{{"name", name}, {"role", "test"}}});
  write_manifest(root, m);
}

}  // namespace reloc::eval::testing
