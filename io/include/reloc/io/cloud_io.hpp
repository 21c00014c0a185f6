#pragma once
// Point-cloud file readers/writers. All throw IoError naming the file on bad input.
#include <cstdint>
#include <string>
#include <vector>

#include "reloc/core/point_cloud.hpp"
#include "reloc/io/labels.hpp"

namespace reloc {

// KITTI/native velodyne .bin: float32 x, y, z, intensity per point.
PointCloud read_kitti_bin(const std::string& path);
void write_kitti_bin(const std::string& path, const PointCloud& cloud);
// Same layout from memory (fuzzing, network payloads); `name` is used in error messages.
PointCloud decode_kitti_bin(const uint8_t* data, std::size_t size, const std::string& name);

// NCLT velodyne_sync .bin: uint16 x, y, z, uint8 intensity, uint8 laser; metres = v * 0.005 - 100.
PointCloud read_nclt_bin(const std::string& path);
PointCloud decode_nclt_bin(const uint8_t* data, std::size_t size, const std::string& name);
void write_nclt_bin(const std::string& path, const PointCloud& cloud);  // for tests and tools

// Oxford Radar RobotCar velodyne_left/<ts>.bin: float32 planar, 4 rows (x, y, z, i) of N.
PointCloud read_oxford_bin(const std::string& path);
PointCloud decode_oxford_bin(const uint8_t* data, std::size_t size, const std::string& name);
void write_oxford_bin(const std::string& path, const PointCloud& cloud);

// PCD / PLY through PCL (fields x y z [intensity]).
PointCloud read_pcd(const std::string& path);
void write_pcd(const std::string& path, const PointCloud& cloud, bool binary = true);
PointCloud read_ply(const std::string& path);
void write_ply(const std::string& path, const PointCloud& cloud);

enum class CloudFormat { kKittiBin, kNcltBin, kOxfordBin, kPcd, kPly };
// "kitti"/"bin", "nclt", "oxford", "pcd", "ply"; throws std::invalid_argument otherwise.
CloudFormat parse_cloud_format(const std::string& name);
PointCloud read_cloud(const std::string& path, CloudFormat format);
// By extension: .pcd, .ply, .bin (KITTI layout).
PointCloud read_cloud(const std::string& path);

// Simulator labels: uint16 class + uint16 flags per point.
std::vector<PointLabel> read_labels(const std::string& path);
void write_labels(const std::string& path, const std::vector<PointLabel>& labels);

}  // namespace reloc
