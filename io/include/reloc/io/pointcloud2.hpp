#pragma once
// sensor_msgs/PointCloud2 decoding as robots send it, from a plain view of the message (no DDS,
// no ROS): any field order and offsets, point_step padding, x/y/z as float32 or float64, an
// optional intensity (float32/float64/uint8/uint16), either byte order, organized clouds
// (height > 1, row_step padding) and the NaN/Inf points they carry (skipped, counted). Every
// malformed message gets an error naming the fault instead of a cloud; nothing reads out of bounds.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "reloc/core/point_cloud.hpp"

namespace reloc {

// sensor_msgs/PointField datatype constants.
enum class Pc2Type : uint8_t {
  kInt8 = 1,
  kUint8 = 2,
  kInt16 = 3,
  kUint16 = 4,
  kInt32 = 5,
  kUint32 = 6,
  kFloat32 = 7,
  kFloat64 = 8
};
// Bytes of one element of `datatype`, 0 when it is not a PointField datatype.
std::size_t pc2_type_size(uint8_t datatype);

struct Pc2Field {
  std::string name;
  uint32_t offset = 0;
  uint8_t datatype = 0;
  uint32_t count = 1;
};

// The PointCloud2 fields that describe the payload; `data` is borrowed.
struct Pc2View {
  uint32_t height = 0;
  uint32_t width = 0;
  std::vector<Pc2Field> fields;
  bool is_bigendian = false;
  uint32_t point_step = 0;
  uint32_t row_step = 0;
  const uint8_t* data = nullptr;
  std::size_t data_size = 0;
};

struct Pc2Limits {
  std::size_t max_points = 2'000'000;  // width * height above this: refused
  std::size_t max_point_step = 4096;  // bytes per point
};

struct Pc2Decoded {
  PointCloud cloud;  // finite points only; intensity filled when the message has one
  std::size_t skipped = 0;  // points with a non-finite x, y or z
  bool has_intensity = false;
};

// The cloud, or the fault in `error` (one sentence naming the field and the values).
std::optional<Pc2Decoded> decode_pointcloud2(const Pc2View& msg, std::string& error, const Pc2Limits& limits = {});

}  // namespace reloc
