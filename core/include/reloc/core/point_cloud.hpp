#pragma once
// A LiDAR scan in its sensor frame: xyz plus intensity, float32 like every on-disk format.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace reloc {

struct PointCloud {
  std::vector<Eigen::Vector3f> xyz;
  std::vector<float> intensity;  // same length as xyz, or empty when the source has none

  std::size_t size() const { return xyz.size(); }
  bool empty() const { return xyz.empty(); }
  void reserve(std::size_t n) {
    xyz.reserve(n);
    intensity.reserve(n);
  }
  void push_back(const Eigen::Vector3f& p, float i = 0.f) {
    xyz.push_back(p);
    intensity.push_back(i);
  }
};

// Per-point simulator labels (labels/NNNNNN.label: uint16 class id + uint16 flags per point).
enum class PointClass : uint16_t {
  kUnknown = 0,
  kGround = 1,
  kBuilding = 2,
  kVegetation = 3,
  kPole = 4,
  kParkedCar = 5,
  kMovingCar = 6,
  kPedestrian = 7,
  kWall = 8,
};
constexpr uint16_t kLabelDynamicFlag = 1;
const char* point_class_name(PointClass c);

struct PointLabel {
  uint16_t cls = 0;
  uint16_t flags = 0;
  bool dynamic() const { return (flags & kLabelDynamicFlag) != 0; }
};

}  // namespace reloc
