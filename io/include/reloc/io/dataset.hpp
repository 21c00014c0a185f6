#pragma once
// Datasets of sequences (scans + world<-lidar poses), in the native KITTI-like layout
//   ROOT/dataset.json, ROOT/SEQ/velodyne/NNNNNN.bin, ROOT/SEQ/poses.txt, ROOT/SEQ/times.txt,
//   optional ROOT/SEQ/labels/NNNNNN.label
// plus readers for NCLT and Oxford Radar RobotCar sequences.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "reloc/io/cloud_io.hpp"
#include "reloc/core/geometry.hpp"
#include "reloc/core/pose_tracker.hpp"

namespace reloc {

struct Sequence {
  std::string name;
  std::string role;  // "train" or "test"
  CloudFormat format = CloudFormat::kKittiBin;
  std::vector<std::string> scan_paths;  // absolute/relative paths, one per scan
  std::vector<std::string> label_paths;  // empty or one per scan
  std::vector<Pose, Eigen::aligned_allocator<Pose>> T_world_lidar;  // one per scan
  std::vector<double> times;  // seconds, one per scan
  // Odometry since the previous scan (odometry.txt), empty or one per scan (the first: identity).
  std::vector<OdometryStep> odometry;
  std::size_t size() const { return scan_paths.size(); }
  PointCloud scan(std::size_t i) const { return read_cloud(scan_paths.at(i), format); }
};

struct Dataset {
  std::string root;
  std::string name;
  nlohmann::json manifest;  // the whole dataset.json (sensor model, seed, ...)
  std::vector<Sequence> sequences;
  std::vector<const Sequence*> with_role(const std::string& role) const;
  const Sequence& sequence(const std::string& name) const;  // throws std::out_of_range
};

// KITTI poses.txt: 12 numbers per line. Throws IoError naming file:line for a wrong column
// count, a non-number or a non-finite value.
std::vector<Pose, Eigen::aligned_allocator<Pose>> read_kitti_poses(const std::string& path);
void write_kitti_poses(const std::string& path, const std::vector<Pose, Eigen::aligned_allocator<Pose>>& poses);
std::vector<double> read_times(const std::string& path);
void write_times(const std::string& path, const std::vector<double>& times);
// odometry.txt: per scan, the KITTI row of T_prev_curr and the 1-sigma rotation (rad) and
// translation (m) noise of each axis (isotropic; writing keeps the largest axis of each block):
// 14 numbers; '#' lines are comments. Throws IoError naming
// file:line for a wrong count, a non-finite or a negative sigma.
std::vector<OdometryStep> read_odometry(const std::string& path);
void write_odometry(const std::string& path, const std::vector<OdometryStep>& steps, const std::string& comment = {});

// One native sequence directory (velodyne/, poses.txt, times.txt). Scan and pose counts must match.
Sequence load_native_sequence(const std::string& dir, const std::string& name, const std::string& role);
// ROOT/dataset.json with {"name", "sequences": [{"name", "role"}], ...}.
Dataset load_dataset(const std::string& root);
void write_manifest(const std::string& root, const nlohmann::json& manifest);  // atomic write

// NCLT: DIR/velodyne_sync/<utime>.bin with a groundtruth_<date>.csv (utime,x,y,z,roll,pitch,yaw);
// each scan gets the ground-truth row nearest in time; scans whose nearest row is NaN or farther
// than max_dt_s are dropped.
Sequence load_nclt_sequence(const std::string& dir, const std::string& groundtruth_csv, const std::string& role,
                            double max_dt_s = 0.1);
// Oxford: DIR/velodyne_left/<ts>.bin with a pose CSV (timestamp,x,y,z,qx,qy,qz,qw; header line).
Sequence load_oxford_sequence(const std::string& dir, const std::string& pose_csv, const std::string& role,
                              double max_dt_s = 0.1);

}  // namespace reloc
