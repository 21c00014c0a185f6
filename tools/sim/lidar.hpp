#pragma once
// Spinning multi-beam LiDAR: presets for the Velodyne HDL-32E (QEOxford's sensor), VLP-16 and
// HDL-64E, and the scan simulation (one ray per beam and azimuth step, OpenMP over azimuths).
#include <cstdint>
#include <string>
#include <vector>

#include "raycast.hpp"
#include "reloc/common/geometry.hpp"
#include "reloc/common/point_cloud.hpp"

namespace reloc::sim {

struct SensorModel {
  std::string model = "HDL-32E";
  std::vector<double> elevations_deg;  // one per beam, ascending
  double az_res_deg = 0.2;
  double rate_hz = 10;
  double max_range = 100;
  double min_range = 1.0;
  double range_noise = 0.02;  // gaussian sigma, metres
  double dropout = 0.01;      // base probability that a return is lost
  double mount_height = 2.0;  // above the road surface
  int beams() const { return static_cast<int>(elevations_deg.size()); }
  int az_steps() const;
};

// "hdl32" (HDL-32E), "vlp16" (VLP-16), "hdl64" (HDL-64E); throws std::invalid_argument otherwise.
SensorModel sensor_preset(const std::string& name);
// Replaces the beam table by `beams` elevations spread evenly over the preset's span.
void set_beam_count(SensorModel* sensor, int beams);

struct Scan {
  PointCloud cloud;  // LiDAR frame
  std::vector<PointLabel> labels;
};

// One revolution from world <- lidar pose `pose`. scan_key seeds every random decision
// (noise, dropouts, porosity) per ray, so the result does not depend on the thread count.
Scan simulate_scan(const Raycaster& caster, const SensorModel& sensor, const Pose& pose,
                   const std::vector<uint8_t>& group_on, const DynamicScene* dynamic,
                   uint64_t scan_key);

}  // namespace reloc::sim
