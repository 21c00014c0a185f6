// Raw binary scan layouts (KITTI/native, NCLT, Oxford) and simulator labels.
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "reloc/io/cloud_io.hpp"
#include "reloc/io/io_error.hpp"

namespace reloc {
namespace {

std::vector<uint8_t> read_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw IoError(path, 0, "cannot open file");
  std::vector<uint8_t> b((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (f.bad()) throw IoError(path, 0, "read error");
  return b;
}

void write_bytes(const std::string& path, const void* data, std::size_t size) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) throw IoError(path, 0, "cannot open file for writing");
  f.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!f) throw IoError(path, 0, "write failed (disk full?)");
}

template <typename T>
T load(const uint8_t* p) {  // unaligned little-endian load (x86/ARM hosts are LE)
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

void check_record_size(std::size_t size, std::size_t record, const std::string& name, const char* layout) {
  if (size % record != 0)
    throw IoError(name, 0,
                  "truncated or not a " + std::string(layout) + " file: " + std::to_string(size) +
                      " bytes is not a multiple of the " + std::to_string(record) + "-byte point record");
}

}  // namespace

PointCloud decode_kitti_bin(const uint8_t* data, std::size_t size, const std::string& name) {
  check_record_size(size, 16, name, "KITTI float32 x,y,z,i");
  PointCloud c;
  const std::size_t n = size / 16;
  c.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const uint8_t* p = data + 16 * i;
    c.push_back({load<float>(p), load<float>(p + 4), load<float>(p + 8)}, load<float>(p + 12));
  }
  return c;
}

PointCloud read_kitti_bin(const std::string& path) {
  const auto b = read_bytes(path);
  return decode_kitti_bin(b.data(), b.size(), path);
}

void write_kitti_bin(const std::string& path, const PointCloud& cloud) {
  std::vector<float> buf(cloud.size() * 4);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    buf[4 * i] = cloud.xyz[i].x();
    buf[4 * i + 1] = cloud.xyz[i].y();
    buf[4 * i + 2] = cloud.xyz[i].z();
    buf[4 * i + 3] = cloud.intensity.empty() ? 0.f : cloud.intensity[i];
  }
  write_bytes(path, buf.data(), buf.size() * sizeof(float));
}

PointCloud decode_nclt_bin(const uint8_t* data, std::size_t size, const std::string& name) {
  check_record_size(size, 8, name, "NCLT uint16 x,y,z,uint8 i,l");
  PointCloud c;
  const std::size_t n = size / 8;
  c.reserve(n);
  auto m = [](uint16_t v) { return static_cast<float>(v * 0.005 - 100.0); };
  for (std::size_t i = 0; i < n; ++i) {
    const uint8_t* p = data + 8 * i;
    c.push_back({m(load<uint16_t>(p)), m(load<uint16_t>(p + 2)), m(load<uint16_t>(p + 4))}, static_cast<float>(p[6]));
  }
  return c;
}

PointCloud read_nclt_bin(const std::string& path) {
  const auto b = read_bytes(path);
  return decode_nclt_bin(b.data(), b.size(), path);
}

void write_nclt_bin(const std::string& path, const PointCloud& cloud) {
  std::vector<uint8_t> buf(cloud.size() * 8);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      const double v = (cloud.xyz[i][k] + 100.0) / 0.005;
      if (!(v >= 0 && v <= 65535)) throw IoError(path, 0, "point outside NCLT's +-100 m range");
      const auto u = static_cast<uint16_t>(std::lround(v));
      std::memcpy(&buf[8 * i + 2 * k], &u, 2);
    }
    const float in = cloud.intensity.empty() ? 0.f : cloud.intensity[i];
    buf[8 * i + 6] = static_cast<uint8_t>(std::clamp(in, 0.f, 255.f));
    buf[8 * i + 7] = 0;
  }
  write_bytes(path, buf.data(), buf.size());
}

PointCloud decode_oxford_bin(const uint8_t* data, std::size_t size, const std::string& name) {
  check_record_size(size, 16, name, "Oxford planar float32 4xN");
  const std::size_t n = size / 16;
  PointCloud c;
  c.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    auto at = [&](std::size_t row) { return load<float>(data + 4 * (row * n + i)); };
    c.push_back({at(0), at(1), at(2)}, at(3));
  }
  return c;
}

PointCloud read_oxford_bin(const std::string& path) {
  const auto b = read_bytes(path);
  return decode_oxford_bin(b.data(), b.size(), path);
}

void write_oxford_bin(const std::string& path, const PointCloud& cloud) {
  const std::size_t n = cloud.size();
  std::vector<float> buf(4 * n);
  for (std::size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) buf[k * n + i] = cloud.xyz[i][k];
    buf[3 * n + i] = cloud.intensity.empty() ? 0.f : cloud.intensity[i];
  }
  write_bytes(path, buf.data(), buf.size() * sizeof(float));
}

std::vector<PointLabel> read_labels(const std::string& path) {
  const auto b = read_bytes(path);
  check_record_size(b.size(), 4, path, "label (uint16 class, uint16 flags)");
  std::vector<PointLabel> out(b.size() / 4);
  for (std::size_t i = 0; i < out.size(); ++i) {
    out[i].cls = load<uint16_t>(&b[4 * i]);
    out[i].flags = load<uint16_t>(&b[4 * i + 2]);
  }
  return out;
}

void write_labels(const std::string& path, const std::vector<PointLabel>& labels) {
  std::vector<uint16_t> buf(labels.size() * 2);
  for (std::size_t i = 0; i < labels.size(); ++i) {
    buf[2 * i] = labels[i].cls;
    buf[2 * i + 1] = labels[i].flags;
  }
  write_bytes(path, buf.data(), buf.size() * sizeof(uint16_t));
}

CloudFormat parse_cloud_format(const std::string& n) {
  if (n == "kitti" || n == "bin" || n == "native") return CloudFormat::kKittiBin;
  if (n == "nclt") return CloudFormat::kNcltBin;
  if (n == "oxford") return CloudFormat::kOxfordBin;
  if (n == "pcd") return CloudFormat::kPcd;
  if (n == "ply") return CloudFormat::kPly;
  throw std::invalid_argument("unknown point cloud format '" + n + "' (use kitti, nclt, oxford, pcd, ply)");
}

PointCloud read_cloud(const std::string& path, CloudFormat f) {
  switch (f) {
    case CloudFormat::kKittiBin: return read_kitti_bin(path);
    case CloudFormat::kNcltBin: return read_nclt_bin(path);
    case CloudFormat::kOxfordBin: return read_oxford_bin(path);
    case CloudFormat::kPcd: return read_pcd(path);
    case CloudFormat::kPly: return read_ply(path);
  }
  throw IoError(path, 0, "unsupported format");
}

PointCloud read_cloud(const std::string& path) {
  const std::string ext = std::filesystem::path(path).extension().string();
  if (ext == ".pcd") return read_pcd(path);
  if (ext == ".ply") return read_ply(path);
  if (ext == ".bin") return read_kitti_bin(path);
  throw IoError(path, 0, "unknown extension '" + ext + "' (expected .pcd, .ply or .bin)");
}

}  // namespace reloc
