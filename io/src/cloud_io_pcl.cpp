// PCD and PLY through PCL. PCL prints its own errors; we turn failures into IoError.
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include <filesystem>

#include "reloc/io/cloud_io.hpp"
#include "reloc/io/io_error.hpp"
#include "pcd_header.hpp"
#include "ply_header.hpp"

namespace reloc {
namespace {

bool has_field(const pcl::PCLPointCloud2& blob, const char* name) {
  for (const auto& f : blob.fields)
    if (f.name == name) return true;
  return false;
}

PointCloud from_blob(const pcl::PCLPointCloud2& blob, const std::string& path) {
  for (const char* f : {"x", "y", "z"})
    if (!has_field(blob, f)) throw IoError(path, 0, std::string("missing field '") + f + "'");
  const bool with_i = has_field(blob, "intensity");
  PointCloud out;
  if (with_i) {
    pcl::PointCloud<pcl::PointXYZI> c;
    pcl::fromPCLPointCloud2(blob, c);
    out.reserve(c.size());
    for (const auto& p : c.points) out.push_back({p.x, p.y, p.z}, p.intensity);
  } else {
    pcl::PointCloud<pcl::PointXYZ> c;
    pcl::fromPCLPointCloud2(blob, c);
    out.reserve(c.size());
    for (const auto& p : c.points) out.push_back({p.x, p.y, p.z}, 0.f);
  }
  return out;
}

pcl::PointCloud<pcl::PointXYZI> to_pcl(const PointCloud& cloud) {
  pcl::PointCloud<pcl::PointXYZI> c;
  c.resize(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    auto& p = c.points[i];
    p.x = cloud.xyz[i].x();
    p.y = cloud.xyz[i].y();
    p.z = cloud.xyz[i].z();
    p.intensity = cloud.intensity.empty() ? 0.f : cloud.intensity[i];
  }
  c.width = static_cast<uint32_t>(cloud.size());
  c.height = 1;
  return c;
}

void require_file(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw IoError(path, 0, "no such file");
}

}  // namespace

PointCloud read_pcd(const std::string& path) {
  require_file(path);
  detail::validate_pcd_file(path);
  pcl::PCLPointCloud2 blob;
  pcl::PCDReader reader;
  int rc = -1;
  try {
    rc = reader.read(path, blob);
  } catch (const std::exception& e) {
    throw IoError(path, 0, std::string("bad PCD: ") + e.what());
  }
  if (rc < 0) throw IoError(path, 0, "bad PCD header or data (PCL error " + std::to_string(rc) + ")");
  const std::size_t need = static_cast<std::size_t>(blob.width) * blob.height * blob.point_step;
  if (blob.data.size() < need) throw IoError(path, 0, "PCD data shorter than its header declares");
  return from_blob(blob, path);
}

void write_pcd(const std::string& path, const PointCloud& cloud, bool binary) {
  const auto c = to_pcl(cloud);
  if (c.empty() || pcl::io::savePCDFile(path, c, binary) != 0)
    throw IoError(path, 0, c.empty() ? "cannot write an empty PCD" : "cannot write PCD");
}

PointCloud read_ply(const std::string& path) {
  require_file(path);
  detail::validate_ply_file(path);
  pcl::PCLPointCloud2 blob;
  pcl::PLYReader reader;
  int rc = -1;
  try {
    rc = reader.read(path, blob);
  } catch (const std::exception& e) {
    throw IoError(path, 0, std::string("bad PLY: ") + e.what());
  }
  if (rc < 0) throw IoError(path, 0, "bad PLY header or data (PCL error " + std::to_string(rc) + ")");
  return from_blob(blob, path);
}

void write_ply(const std::string& path, const PointCloud& cloud) {
  const auto c = to_pcl(cloud);
  if (c.empty() || pcl::io::savePLYFileBinary(path, c) != 0)
    throw IoError(path, 0, c.empty() ? "cannot write an empty PLY" : "cannot write PLY");
}

}  // namespace reloc
