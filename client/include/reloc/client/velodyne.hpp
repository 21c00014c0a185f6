#pragma once
// Velodyne VLP-16 / HDL-32E UDP data packets -> points -> revolutions, and a pcap reader.
// Data packet payload (1206 bytes): 12 blocks of [uint16 flag 0xEEFF, uint16 azimuth (deg*100),
// 32 x (uint16 distance in 2 mm units, uint8 intensity)], then uint32 timestamp (us past the
// hour) and 2 factory bytes (return mode, product id 0x21 HDL-32E / 0x22 VLP-16). All LE.
// Frame: x forward, y left, z up (the ROS velodyne driver's): x = r cos(el) cos(az),
// y = -r cos(el) sin(az), z = r sin(el), azimuth clockwise seen from above.
#include <cstddef>
#include <functional>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "reloc/core/point_cloud.hpp"

namespace reloc::client {

enum class VelodyneModel { kVlp16, kHdl32e };

constexpr std::size_t kVelodynePacketSize = 1206;
constexpr int kVelodyneBlocks = 12;
constexpr int kVelodyneChannels = 32;
constexpr uint16_t kVelodyneBlockFlag = 0xEEFF;
constexpr uint8_t kProductHdl32e = 0x21;
constexpr uint8_t kProductVlp16 = 0x22;

// Elevation (degrees) of each laser id, in firing order.
const std::vector<double>& velodyne_elevations(VelodyneModel model);
// "vlp16" / "hdl32e"; throws std::invalid_argument otherwise.
VelodyneModel parse_velodyne_model(const std::string& name);
// From the factory byte; nullopt for an unknown product id.
std::optional<VelodyneModel> velodyne_model_from_product(uint8_t product_id);

struct VelodynePoint {
  float x, y, z, intensity;
  uint16_t azimuth;  // deg * 100 of the firing (VLP-16: interpolated for the second firing)
  uint8_t laser;
};

struct VelodynePacket {
  bool ok = false;
  std::string error;  // why not ok (wrong size); per-block problems count in bad_blocks
  std::vector<VelodynePoint> points;  // returns with distance > 0, in packet order
  uint32_t timestamp_us = 0;
  uint8_t return_mode = 0, product_id = 0;
  int bad_blocks = 0;  // blocks skipped for a wrong flag or an azimuth >= 36000
  uint16_t first_azimuth = 0, last_azimuth = 0;  // of the valid blocks
};

// Safe on arbitrary bytes: never reads past size, never throws.
VelodynePacket decode_velodyne_packet(const uint8_t* data, std::size_t size, VelodyneModel model,
                                      float min_range_m = 0.3f);

// Groups the points of consecutive packets into revolutions: a revolution ends when the
// azimuth wraps (drops by more than 180 deg).
class RevolutionAssembler {
 public:
  // Returns a completed revolution when this packet starts a new one.
  std::optional<PointCloud> add(const VelodynePacket& packet);
  std::optional<PointCloud> flush();  // the partial revolution, if any
  std::size_t revolutions() const { return revolutions_; }

 private:
  PointCloud current_;
  int last_azimuth_ = -1;
  std::size_t revolutions_ = 0;
};

// Classic pcap (us or ns timestamps, either byte order), Ethernet (optionally VLAN) or Linux
// cooked captures, IPv4/UDP. Calls on_payload for each UDP payload to dst_port (0: any).
// Throws IoError for a file that is not pcap; a truncated last record ends the read quietly.
struct PcapStats {
  std::size_t records = 0, udp_payloads = 0, skipped = 0;
};
PcapStats read_pcap_udp(const std::string& path, uint16_t dst_port,
                        const std::function<void(const uint8_t*, std::size_t)>& on_payload);

}  // namespace reloc::client
