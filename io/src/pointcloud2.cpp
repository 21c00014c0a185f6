#include "reloc/io/pointcloud2.hpp"

#include <cmath>
#include <cstring>

namespace reloc {

std::size_t pc2_type_size(uint8_t datatype) {
  switch (static_cast<Pc2Type>(datatype)) {
    case Pc2Type::kInt8:
    case Pc2Type::kUint8: return 1;
    case Pc2Type::kInt16:
    case Pc2Type::kUint16: return 2;
    case Pc2Type::kInt32:
    case Pc2Type::kUint32:
    case Pc2Type::kFloat32: return 4;
    case Pc2Type::kFloat64: return 8;
  }
  return 0;
}

namespace {

constexpr bool kHostBigEndian =
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
    true;
#else
    false;
#endif

// One field's element as a double, from a pointer already checked to have its bytes.
double read_value(const uint8_t* p, uint8_t datatype, bool swap) {
  uint8_t b[8];
  const std::size_t n = pc2_type_size(datatype);
  for (std::size_t i = 0; i < n; ++i) b[i] = swap ? p[n - 1 - i] : p[i];
  switch (static_cast<Pc2Type>(datatype)) {
    case Pc2Type::kInt8: {
      int8_t v;
      std::memcpy(&v, b, 1);
      return v;
    }
    case Pc2Type::kUint8: return b[0];
    case Pc2Type::kInt16: {
      int16_t v;
      std::memcpy(&v, b, 2);
      return v;
    }
    case Pc2Type::kUint16: {
      uint16_t v;
      std::memcpy(&v, b, 2);
      return v;
    }
    case Pc2Type::kInt32: {
      int32_t v;
      std::memcpy(&v, b, 4);
      return v;
    }
    case Pc2Type::kUint32: {
      uint32_t v;
      std::memcpy(&v, b, 4);
      return v;
    }
    case Pc2Type::kFloat32: {
      float v;
      std::memcpy(&v, b, 4);
      return v;
    }
    case Pc2Type::kFloat64: {
      double v;
      std::memcpy(&v, b, 8);
      return v;
    }
  }
  return 0;
}

const Pc2Field* find_field(const std::vector<Pc2Field>& fields, const char* name, std::string& error) {
  const Pc2Field* found = nullptr;
  for (const auto& f : fields) {
    if (f.name != name) continue;
    if (found) {
      error = std::string("field '") + name + "' appears twice";
      return nullptr;
    }
    found = &f;
  }
  return found;
}

// Empty when `f` fits in a point of `point_step` bytes, else why not.
std::string check_field(const Pc2Field& f, uint32_t point_step, bool coordinate) {
  const std::size_t size = pc2_type_size(f.datatype);
  if (size == 0) return "field '" + f.name + "' has unsupported datatype " + std::to_string(f.datatype);
  if (coordinate && f.datatype != static_cast<uint8_t>(Pc2Type::kFloat32) &&
      f.datatype != static_cast<uint8_t>(Pc2Type::kFloat64))
    return "field '" + f.name + "' must be FLOAT32 or FLOAT64, got datatype " + std::to_string(f.datatype);
  if (f.count != 1) return "field '" + f.name + "' has count " + std::to_string(f.count) + " (only 1 is supported)";
  if (static_cast<uint64_t>(f.offset) + size > point_step)
    return "field '" + f.name + "' at offset " + std::to_string(f.offset) + " (" + std::to_string(size) +
           " bytes) lies outside point_step " + std::to_string(point_step);
  return {};
}

}  // namespace

std::optional<Pc2Decoded> decode_pointcloud2(const Pc2View& m, std::string& error, const Pc2Limits& limits) {
  error.clear();
  if (m.width == 0 || m.height == 0) {
    error = "empty cloud: width " + std::to_string(m.width) + ", height " + std::to_string(m.height);
    return std::nullopt;
  }
  const uint64_t points = static_cast<uint64_t>(m.width) * m.height;
  if (points > limits.max_points) {
    error = "cloud of " + std::to_string(m.width) + " x " + std::to_string(m.height) + " points exceeds the limit of " +
            std::to_string(limits.max_points);
    return std::nullopt;
  }
  if (m.point_step == 0 || m.point_step > limits.max_point_step) {
    error = "point_step " + std::to_string(m.point_step) + " outside 1.." + std::to_string(limits.max_point_step);
    return std::nullopt;
  }
  const uint64_t row_bytes = static_cast<uint64_t>(m.width) * m.point_step;
  if (m.row_step < row_bytes) {
    error = "row_step " + std::to_string(m.row_step) + " < width * point_step = " + std::to_string(row_bytes);
    return std::nullopt;
  }
  // The last row needs only width * point_step bytes, but ROS 2 writers always send
  // row_step * height; demand that, as sensor_msgs' own iterators assume it.
  const uint64_t need = static_cast<uint64_t>(m.row_step) * m.height;
  if (m.data == nullptr || m.data_size < need) {
    error = "data has " + std::to_string(m.data_size) + " bytes, row_step * height needs " + std::to_string(need);
    return std::nullopt;
  }
  const char* names[3] = {"x", "y", "z"};
  const Pc2Field* xyz[3];
  for (int k = 0; k < 3; ++k) {
    xyz[k] = find_field(m.fields, names[k], error);
    if (!error.empty()) return std::nullopt;
    if (!xyz[k]) {
      error = std::string("missing field '") + names[k] + "' (fields:";
      for (const auto& f : m.fields) error += " " + f.name;
      error += ")";
      return std::nullopt;
    }
    error = check_field(*xyz[k], m.point_step, true);
    if (!error.empty()) return std::nullopt;
  }
  const Pc2Field* in = find_field(m.fields, "intensity", error);
  if (!error.empty()) return std::nullopt;
  if (in) {
    error = check_field(*in, m.point_step, false);
    if (!error.empty()) return std::nullopt;
  }
  const bool swap = m.is_bigendian != kHostBigEndian;
  Pc2Decoded out;
  out.has_intensity = in != nullptr;
  out.cloud.xyz.reserve(points);
  if (in) out.cloud.intensity.reserve(points);
  constexpr uint8_t kF32 = static_cast<uint8_t>(Pc2Type::kFloat32);
  const bool fast = !swap && xyz[0]->datatype == kF32 && xyz[1]->datatype == kF32 && xyz[2]->datatype == kF32 &&
                    (!in || in->datatype == kF32);
  if (fast) {  // what nearly every driver sends: native-order float32, no per-value dispatch
    for (uint32_t r = 0; r < m.height; ++r) {
      const uint8_t* row = m.data + static_cast<std::size_t>(r) * m.row_step;
      for (uint32_t c = 0; c < m.width; ++c) {
        const uint8_t* p = row + static_cast<std::size_t>(c) * m.point_step;
        float x, y, z;
        std::memcpy(&x, p + xyz[0]->offset, 4);
        std::memcpy(&y, p + xyz[1]->offset, 4);
        std::memcpy(&z, p + xyz[2]->offset, 4);
        if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) {
          ++out.skipped;
          continue;
        }
        out.cloud.xyz.emplace_back(x, y, z);
        if (in) {
          float i;
          std::memcpy(&i, p + in->offset, 4);
          out.cloud.intensity.push_back(i);
        }
      }
    }
    return out;
  }
  for (uint32_t r = 0; r < m.height; ++r) {
    const uint8_t* row = m.data + static_cast<std::size_t>(r) * m.row_step;
    for (uint32_t c = 0; c < m.width; ++c) {
      const uint8_t* p = row + static_cast<std::size_t>(c) * m.point_step;
      const double x = read_value(p + xyz[0]->offset, xyz[0]->datatype, swap);
      const double y = read_value(p + xyz[1]->offset, xyz[1]->datatype, swap);
      const double z = read_value(p + xyz[2]->offset, xyz[2]->datatype, swap);
      if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) {
        ++out.skipped;
        continue;
      }
      out.cloud.xyz.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
      if (in) out.cloud.intensity.push_back(static_cast<float>(read_value(p + in->offset, in->datatype, swap)));
    }
  }
  return out;
}

}  // namespace reloc
