#pragma once
// Simulated odometry (wheels/IMU/LiDAR odometry) between consecutive scans of a drive, with known
// drift, for the tracking benchmark (issue #16). Written as SEQ/odometry.txt (io/dataset.hpp).
#include <cstdint>
#include <string>
#include <vector>

#include "reloc/core/geometry.hpp"
#include "reloc/core/pose_tracker.hpp"

namespace reloc::sim {

struct OdometryNoise {
  // Translation drift as a fraction of the distance driven: the odometry over- or under-states
  // every step's length by this much (a scale error, sign drawn per drive) and adds white noise of
  // this much per axis (1 sigma). 0.01 = "1 % drift".
  double drift = 0.01;
  double rot_drift = 0.001;  // rotation noise per metre driven (rad/m, 1 sigma per axis)
  double min_sigma_t = 0.005;  // noise of a step that barely moves (m, 1 sigma)
  double min_sigma_r = 0.0005;  // (rad)
  // Empty when valid, else the bad field.
  std::string validate() const;
};

// One step per pose: step 0 is the identity (no motion before the first scan); step i is the
// noisy T_prev_curr from pose i-1 to pose i, with the covariance that covers its noise (scale
// error and white noise together). Deterministic in seed.
std::vector<OdometryStep> simulate_odometry(const std::vector<Pose, Eigen::aligned_allocator<Pose>>& T_world_lidar,
                                            const OdometryNoise& noise, uint64_t seed);
// The comment line odometry.txt starts with: the noise it was drawn with.
std::string odometry_comment(const OdometryNoise& noise, uint64_t seed);

// Writes SEQ/odometry.txt for every sequence of the dataset at `root` (from its poses.txt), each
// sequence with its own stream of `seed`. Returns the number of sequences written.
int write_dataset_odometry(const std::string& root, const OdometryNoise& noise, uint64_t seed);

}  // namespace reloc::sim
