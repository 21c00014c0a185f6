#pragma once
// Shared helpers for the simulator tests.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "reloc/sim/generate.hpp"

namespace reloc::sim::testing {

// A fresh, empty directory under the system temp dir.
inline std::string temp_dir(const std::string& name) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("reloc_sim_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

// The tiny world with the full-resolution HDL-32E (0.2 deg, 1800 azimuth steps).
inline GenConfig tiny_hdl32(int scans = 30) {
  GenConfig c = preset_config("tiny");
  c.sensor = sensor_preset("hdl32");
  c.scans = scans;
  c.progress = false;
  return c;
}

inline Scan scan_of(const Plan& plan, const Raycaster& caster, const GenConfig& cfg, std::size_t drive, std::size_t k) {
  const Drive& d = plan.drives.at(drive);
  const DynamicScene dyn(dynamic_prims(plan.world, d, k), d.T_world_lidar.at(k).translation(), cfg.sensor.max_range);
  return simulate_scan(caster, cfg.sensor, d.T_world_lidar[k], d.group_on, &dyn,
                       scan_key(cfg.seed, d.spec.index, static_cast<int>(k)), sensor_time(cfg.seed, d, k));
}

// Two scans of the same pose, point for point (thread-count independence).
inline void expect_same_scan(const Scan& a, const Scan& b) {
  ASSERT_EQ(a.cloud.size(), b.cloud.size());
  for (std::size_t i = 0; i < a.cloud.size(); ++i) {
    ASSERT_EQ(a.cloud.xyz[i], b.cloud.xyz[i]);
    ASSERT_EQ(a.cloud.intensity[i], b.cloud.intensity[i]);
    ASSERT_EQ(a.labels[i].cls, b.labels[i].cls);
  }
}

}  // namespace reloc::sim::testing
