#pragma once
// A LiDAR scan in its sensor frame: xyz plus intensity, float32 like every on-disk format.
#include <Eigen/Core>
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

}  // namespace reloc
