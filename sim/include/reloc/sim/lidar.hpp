#pragma once
// LiDAR sensors and the scan simulation. Spinning multi-beam presets for the Velodyne HDL-32E
// (QEOxford's sensor), VLP-16 and HDL-64E (one ray per beam and azimuth step, OpenMP over
// azimuths), and a Livox-like solid-state sensor whose two rotating prisms draw a non-repetitive
// rosette inside a forward cone (one ray per sample time).
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "reloc/sim/raycast.hpp"
#include "reloc/core/geometry.hpp"
#include "reloc/core/point_cloud.hpp"
#include "reloc/io/labels.hpp"

namespace reloc::sim {

enum class ScanPattern : uint8_t { kSpinning, kRosette };

struct SensorModel {
  std::string model = "HDL-32E";
  ScanPattern pattern = ScanPattern::kSpinning;
  std::vector<double> elevations_deg;  // one per beam, ascending
  double az_res_deg = 0.2;
  double rate_hz = 10;
  double max_range = 100;
  double min_range = 1.0;
  double range_noise = 0.02;  // gaussian sigma, metres
  double dropout = 0.01;  // base probability that a return is lost
  double mount_height = 2.0;  // above the road surface (walks: the mean hand-held height)
  // Rosette only (Risley prism pair): the beam leaves at angle |d(t)| from the x axis, towards
  // arg d(t), with d(t) = r1 exp(i 2 pi f1 t) + r2 exp(i 2 pi f2 t) and r1 + r2 = fov / 2. An
  // irrational f1 / f2 never closes the curve, so every scan covers other directions.
  double fov_deg = 70.4;  // full cone angle
  int points_per_scan = 5000;
  std::array<double, 2> prism_hz{0, 0};
  double prism_share = 0.5;  // r1 / (r1 + r2); 0.5 passes through the centre (densest there)
  int beams() const { return static_cast<int>(elevations_deg.size()); }
  int az_steps() const;
  int rays_per_scan() const;
};

// "hdl32" (HDL-32E), "vlp16" (VLP-16), "hdl64" (HDL-64E), "livox" (Livox Mid-70-like rosette);
// throws std::invalid_argument otherwise.
SensorModel sensor_preset(const std::string& name);
const std::vector<std::string>& sensor_names();
// Replaces the beam table by `beams` elevations spread evenly over the preset's span (spinning
// sensors only; throws std::invalid_argument for a rosette).
void set_beam_count(SensorModel* sensor, int beams);

// Rosette: the unit ray direction in the LiDAR frame (x forward) at sensor time t, seconds.
Eigen::Vector3d rosette_direction(const SensorModel& sensor, double t);

struct Scan {
  PointCloud cloud;  // LiDAR frame
  std::vector<PointLabel> labels;
};

// One scan (a revolution, or one frame of the rosette) from world <- lidar pose T_world_lidar.
// scan_key seeds every random decision (noise, dropouts, porosity) per ray, so the result does
// not depend on the thread count. sensor_time (s) is when the scan starts on the sensor's clock:
// it sets the prism angles of a rosette (spinning sensors ignore it).
Scan simulate_scan(const Raycaster& caster, const SensorModel& sensor, const Pose& T_world_lidar,
                   const std::vector<uint8_t>& group_on, const DynamicScene* dynamic, uint64_t scan_key,
                   double sensor_time = 0.0);

}  // namespace reloc::sim
