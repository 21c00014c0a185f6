#pragma once
// Training data for the trainer tests: the reloc_sim `tiny` preset when the simulator binary is
// built, else a small seeded synthetic street (ground, building walls, poles, boxes) sampled as
// surface points and cut into LiDAR-frame scans along a few traversals, written in the native
// layout with reloc::write_kitti_bin.
#include <Eigen/Geometry>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "reloc/io/cloud_io.hpp"
#include "reloc/io/dataset.hpp"
#include "test_util.hpp"

namespace reloc::test {

inline std::vector<Eigen::Vector3f> synthetic_world(uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  std::vector<Eigen::Vector3f> w;
  auto box = [&](float x0, float x1, float y0, float y1, float z0, float z1, float step) {
    for (float x = x0; x <= x1; x += step)
      for (float z = z0; z <= z1; z += step) {
        w.emplace_back(x, y0, z);
        w.emplace_back(x, y1, z);
      }
    for (float y = y0; y <= y1; y += step)
      for (float z = z0; z <= z1; z += step) {
        w.emplace_back(x0, y, z);
        w.emplace_back(x1, y, z);
      }
  };
  for (float x = -20; x <= 80; x += 0.4f)
    for (float y = -16; y <= 16; y += 0.4f) w.emplace_back(x, y, 0.02f * std::sin(0.3f * x) * y);
  // Buildings of seeded lengths/heights/setbacks on both sides: what makes places distinguishable.
  for (int side = -1; side <= 1; side += 2)
    for (float x = -20; x < 80;) {
      const float len = 6 + 10 * u(rng), h = 4 + 8 * u(rng), set = 10 + 3 * u(rng);
      box(x, x + len, side * set, side * (set + 4), 0, h, 0.35f);
      x += len + 1 + 3 * u(rng);
    }
  for (int i = 0; i < 30; ++i) {  // poles
    const float x = -20 + 100 * u(rng), y = (u(rng) < 0.5f ? -1.f : 1.f) * (7 + u(rng));
    for (float z = 0; z < 5; z += 0.2f)
      for (int a = 0; a < 6; ++a) w.emplace_back(x + 0.15f * std::cos(a), y + 0.15f * std::sin(a), z);
  }
  for (int i = 0; i < 15; ++i) {  // parked cars
    const float x = -20 + 100 * u(rng), y = (u(rng) < 0.5f ? -1.f : 1.f) * (5 + u(rng));
    box(x, x + 4.2f, y - 0.9f, y + 0.9f, 0, 1.5f, 0.3f);
  }
  return w;
}

// Writes ROOT/dataset.json and `train_seqs` train sequences (+ one test sequence) of `scans` each.
inline void write_synthetic_dataset(const std::string& root, uint32_t seed, int train_seqs = 3, int scans = 24) {
  namespace fs = std::filesystem;
  const auto world = synthetic_world(seed);
  nlohmann::json seqs = nlohmann::json::array();
  for (int s = 0; s <= train_seqs; ++s) {
    const std::string name = "seq" + std::to_string(s);
    const bool test = s == train_seqs;
    seqs.push_back({{"name", name}, {"role", test ? "test" : "train"}});
    const fs::path dir = fs::path(root) / name;
    fs::create_directories(dir / "velodyne");
    std::vector<Pose, Eigen::aligned_allocator<Pose>> poses;
    std::vector<double> times;
    std::mt19937 rng(seed * 100 + s);
    std::normal_distribution<float> noise(0.f, 0.02f);
    std::uniform_real_distribution<float> keep(0.f, 1.f);
    const double y = (s % 3 - 1) * 1.5 + (test ? 0.7 : 0.0);
    const bool reverse = s == 1;  // one traversal in the other direction
    for (int i = 0; i < scans; ++i) {
      const double x = reverse ? 58.0 - 2.0 * i : 2.0 * i + 0.3 * s;
      // The reversed traversal stays clear of yaw = pi, where the w >= 0 log-quaternion flips sign.
      const double yaw = (reverse ? 0.8 * M_PI : 0.0) + 0.05 * std::sin(0.4 * i + s);
      const Pose pose =
          make_pose(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())), Eigen::Vector3d(x, y, 1.8));
      const Eigen::Matrix3f rt = pose.rotation().cast<float>().transpose();
      const Eigen::Vector3f t = pose.translation().cast<float>();
      PointCloud c;
      for (const auto& p : world) {
        if ((p - t).head<2>().squaredNorm() > 25.f * 25.f || keep(rng) > 0.15f) continue;
        c.push_back(rt * (p - t) + Eigen::Vector3f(noise(rng), noise(rng), noise(rng)), 0.5f);
      }
      char file[32];
      std::snprintf(file, sizeof file, "%06d.bin", i);
      write_kitti_bin((dir / "velodyne" / file).string(), c);
      poses.push_back(pose);
      times.push_back(0.1 * i);
    }
    write_kitti_poses((dir / "poses.txt").string(), poses);
    write_times((dir / "times.txt").string(), times);
  }
  write_manifest(root, {{"name", "synth" + std::to_string(seed)}, {"seed", seed}, {"sequences", seqs}});
}

// The simulator's tiny preset when available (RELOC_BUILD_DIR/tools/sim/reloc_sim), else the
// synthetic street. Returns a description of what was used.
inline std::string make_tiny_dataset(const std::string& root, uint32_t seed, int train_seqs = 3, int scans = 24) {
  const std::string sim = build_dir() + "/tools/sim/reloc_sim";
  if (std::filesystem::exists(sim) && std::getenv("RELOC_TRAINER_TEST_NO_SIM") == nullptr) {
    const std::string cmd =
        sim + " generate --preset tiny --out " + root + " --seed " + std::to_string(seed) + " > " + root + ".log 2>&1";
    if (std::system(cmd.c_str()) == 0 && std::filesystem::exists(root + "/dataset.json")) return "reloc_sim tiny";
    std::filesystem::remove_all(root);
  }
  write_synthetic_dataset(root, seed, train_seqs, scans);
  return "synthetic street";
}

}  // namespace reloc::test
