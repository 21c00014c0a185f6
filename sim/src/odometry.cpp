// Simulated odometry with a known drift (see odometry.hpp).
#include "reloc/sim/odometry.hpp"

#include <cmath>
#include <filesystem>
#include <sstream>
#include <stdexcept>

#include "reloc/io/dataset.hpp"
#include "reloc/sim/rng.hpp"

namespace reloc::sim {

std::string OdometryNoise::validate() const {
  if (!(drift >= 0 && drift < 0.5)) return "odometry drift must be in [0, 0.5)";
  if (!(rot_drift >= 0 && rot_drift < 0.5)) return "odometry rot_drift must be in [0, 0.5) rad/m";
  if (!(min_sigma_t >= 0) || !(min_sigma_r >= 0)) return "odometry min sigmas must be >= 0";
  return {};
}

std::vector<OdometryStep> simulate_odometry(const std::vector<Pose, Eigen::aligned_allocator<Pose>>& T_world_lidar,
                                            const OdometryNoise& noise, uint64_t seed) {
  const std::string err = noise.validate();
  if (!err.empty()) throw std::invalid_argument(err);
  Rng rng(hash_keys(seed, 0x0D0ULL));
  const double scale = 1.0 + (rng.chance(0.5) ? noise.drift : -noise.drift);  // one per drive
  std::vector<OdometryStep> steps(T_world_lidar.size());
  for (std::size_t i = 1; i < T_world_lidar.size(); ++i) {
    const Pose truth = T_world_lidar[i - 1].inverse() * T_world_lidar[i];
    const double length = truth.translation().norm();
    const double sigma_t = std::max(noise.min_sigma_t, noise.drift * length);
    const double sigma_r = std::max(noise.min_sigma_r, noise.rot_drift * length);
    Vector6d white;
    for (int k = 0; k < 6; ++k) white(k) = rng.normal() * (k < 3 ? sigma_r : sigma_t);
    Pose scaled = truth;
    scaled.translation() *= scale;
    // The white noise enters as a right perturbation, the tracker's convention (pose_tracker.hpp).
    steps[i].T_prev_curr = pose_plus(scaled, white);
    // Declared noise: the white part plus the scale error's share of this step (per axis).
    const double scale_t = noise.drift * length;
    for (int k = 0; k < 6; ++k)
      steps[i].covariance(k, k) = k < 3 ? sigma_r * sigma_r : sigma_t * sigma_t + scale_t * scale_t;
  }
  return steps;
}

std::string odometry_comment(const OdometryNoise& noise, uint64_t seed) {
  std::ostringstream s;
  s << "reloc_sim odometry: T_prev_curr (3x4) sigma_r_rad sigma_t_m; drift " << noise.drift << ", rot_drift "
    << noise.rot_drift << " rad/m, seed " << seed;
  return s.str();
}

int write_dataset_odometry(const std::string& root, const OdometryNoise& noise, uint64_t seed) {
  const Dataset ds = load_dataset(root);
  int written = 0;
  for (std::size_t k = 0; k < ds.sequences.size(); ++k) {
    const Sequence& s = ds.sequences[k];
    const uint64_t stream = hash_keys(seed, static_cast<uint64_t>(k));
    const auto path = std::filesystem::path(root) / s.name / "odometry.txt";
    write_odometry(path.string(), simulate_odometry(s.T_world_lidar, noise, stream), odometry_comment(noise, stream));
    ++written;
  }
  return written;
}

}  // namespace reloc::sim
