#include "reloc/client/velodyne.hpp"

#include <cmath>
#include <stdexcept>

namespace reloc::client {

namespace {

uint16_t le16(const uint8_t* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }
uint32_t le32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) | (static_cast<uint32_t>(p[2]) << 16) |
         (static_cast<uint32_t>(p[3]) << 24);
}

constexpr std::size_t kBlockBytes = 100;  // flag 2 + azimuth 2 + 32 * 3
constexpr double kDistanceUnit = 0.002;  // metres per distance count (both models)
constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

}  // namespace

const std::vector<double>& velodyne_elevations(VelodyneModel model) {
  // Laser id order as fired (the manuals' tables).
  static const std::vector<double> vlp16 = {-15, 1, -13, 3, -11, 5, -9, 7, -7, 9, -5, 11, -3, 13, -1, 15};
  static const std::vector<double> hdl32 = {-30.67, -9.33, -29.33, -8.00, -28.00, -6.67, -26.67, -5.33,
                                            -25.33, -4.00, -24.00, -2.67, -22.67, -1.33, -21.33, 0.00,
                                            -20.00, 1.33,  -18.67, 2.67,  -17.33, 4.00,  -16.00, 5.33,
                                            -14.67, 6.67,  -13.33, 8.00,  -12.00, 9.33,  -10.67, 10.67};
  return model == VelodyneModel::kVlp16 ? vlp16 : hdl32;
}

VelodyneModel parse_velodyne_model(const std::string& name) {
  if (name == "vlp16" || name == "VLP-16") return VelodyneModel::kVlp16;
  if (name == "hdl32e" || name == "HDL-32E") return VelodyneModel::kHdl32e;
  throw std::invalid_argument("unknown Velodyne model '" + name + "' (known: vlp16, hdl32e)");
}

std::optional<VelodyneModel> velodyne_model_from_product(uint8_t id) {
  if (id == kProductVlp16) return VelodyneModel::kVlp16;
  if (id == kProductHdl32e) return VelodyneModel::kHdl32e;
  return std::nullopt;
}

VelodynePacket decode_velodyne_packet(const uint8_t* data, std::size_t size, VelodyneModel model, float min_range_m) {
  VelodynePacket out;
  if (data == nullptr || size != kVelodynePacketSize) {
    out.error =
        "Velodyne data packet must be " + std::to_string(kVelodynePacketSize) + " bytes, got " + std::to_string(size);
    return out;
  }
  const auto& elev = velodyne_elevations(model);
  const int lasers = static_cast<int>(elev.size());
  std::vector<double> cos_el(lasers), sin_el(lasers);
  for (int i = 0; i < lasers; ++i) {
    cos_el[i] = std::cos(elev[i] * kDegToRad);
    sin_el[i] = std::sin(elev[i] * kDegToRad);
  }
  // Valid block azimuths first: VLP-16's second firing sits half-way to the next block.
  int az[kVelodyneBlocks];
  for (int b = 0; b < kVelodyneBlocks; ++b) {
    const uint8_t* blk = data + b * kBlockBytes;
    const uint16_t a = le16(blk + 2);
    az[b] = (le16(blk) == kVelodyneBlockFlag && a < 36000) ? a : -1;
    if (az[b] < 0) ++out.bad_blocks;
  }
  bool first = true;
  out.points.reserve(kVelodyneBlocks * kVelodyneChannels);
  for (int b = 0; b < kVelodyneBlocks; ++b) {
    if (az[b] < 0) continue;
    if (first) out.first_azimuth = static_cast<uint16_t>(az[b]);
    first = false;
    out.last_azimuth = static_cast<uint16_t>(az[b]);
    int gap = 0;  // azimuth step to the neighbouring block (centidegrees), wrap-aware
    if (b + 1 < kVelodyneBlocks && az[b + 1] >= 0)
      gap = (az[b + 1] - az[b] + 36000) % 36000;
    else if (b > 0 && az[b - 1] >= 0)
      gap = (az[b] - az[b - 1] + 36000) % 36000;
    if (gap > 1000) gap = 0;  // implausible (dropped blocks): do not extrapolate
    const uint8_t* ch = data + b * kBlockBytes + 4;
    for (int c = 0; c < kVelodyneChannels; ++c, ch += 3) {
      const uint16_t raw = le16(ch);
      if (raw == 0) continue;  // no return
      const double r = raw * kDistanceUnit;
      if (r < min_range_m) continue;
      const int laser = c % lasers;
      int a = az[b];
      if (model == VelodyneModel::kVlp16 && c >= lasers) a = (a + gap / 2) % 36000;
      const double ar = a * 0.01 * kDegToRad;
      const double xy = r * cos_el[laser];
      VelodynePoint p;
      p.x = static_cast<float>(xy * std::cos(ar));
      p.y = static_cast<float>(-xy * std::sin(ar));
      p.z = static_cast<float>(r * sin_el[laser]);
      p.intensity = static_cast<float>(ch[2]);
      p.azimuth = static_cast<uint16_t>(a);
      p.laser = static_cast<uint8_t>(laser);
      out.points.push_back(p);
    }
  }
  const uint8_t* tail = data + kVelodyneBlocks * kBlockBytes;
  out.timestamp_us = le32(tail);
  out.return_mode = tail[4];
  out.product_id = tail[5];
  out.ok = true;
  return out;
}

std::optional<PointCloud> RevolutionAssembler::add(const VelodynePacket& packet) {
  if (!packet.ok) return std::nullopt;
  std::optional<PointCloud> done;
  for (const auto& p : packet.points) {
    // A drop of more than half a turn between consecutive firings is the wrap at 0 deg.
    if (last_azimuth_ >= 0 && p.azimuth + 18000 < last_azimuth_) {
      if (!current_.empty()) {
        done = std::move(current_);
        ++revolutions_;
      }
      current_ = PointCloud();
    }
    last_azimuth_ = p.azimuth;
    current_.push_back(Eigen::Vector3f(p.x, p.y, p.z), p.intensity);
  }
  return done;
}

std::optional<PointCloud> RevolutionAssembler::flush() {
  if (current_.empty()) return std::nullopt;
  PointCloud out = std::move(current_);
  current_ = PointCloud();
  last_azimuth_ = -1;
  ++revolutions_;
  return out;
}

}  // namespace reloc::client
