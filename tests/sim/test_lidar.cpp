// Sensor realism: points per scan, ring structure, range limits, intensity, presets, and
// independence from the OpenMP thread count.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "sim_test_util.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

using namespace reloc;
using namespace reloc::sim;
using reloc::sim::testing::expect_same_scan;
using reloc::sim::testing::scan_of;
using reloc::sim::testing::tiny_hdl32;

namespace {
struct Fixture {
  GenConfig cfg = tiny_hdl32(12);
  Plan plan = make_plan(cfg);
  Raycaster caster{plan.world};
};
Fixture& fx() {
  static Fixture f;
  return f;
}
}  // namespace

TEST(SimLidar, Presets) {
  const SensorModel h32 = sensor_preset("hdl32");
  EXPECT_EQ(h32.beams(), 32);
  EXPECT_NEAR(h32.elevations_deg.front(), -30.67, 1e-9);
  EXPECT_NEAR(h32.elevations_deg.back(), 10.67, 1e-9);
  EXPECT_EQ(h32.az_steps(), 1800);
  EXPECT_DOUBLE_EQ(h32.rate_hz, 10.0);
  const SensorModel v16 = sensor_preset("vlp16");
  EXPECT_EQ(v16.beams(), 16);
  EXPECT_NEAR(v16.elevations_deg.front(), -15, 1e-9);
  EXPECT_NEAR(v16.elevations_deg.back(), 15, 1e-9);
  const SensorModel h64 = sensor_preset("hdl64");
  EXPECT_EQ(h64.beams(), 64);
  EXPECT_TRUE(std::is_sorted(h64.elevations_deg.begin(), h64.elevations_deg.end()));
  EXPECT_THROW(sensor_preset("ouster"), std::invalid_argument);
}

TEST(SimLidar, PointsPerScanLikeAnHdl32e) {
  for (std::size_t k : {0u, 6u, 11u}) {
    const Scan s = scan_of(fx().plan, fx().caster, fx().cfg, 0, k);
    // 57,600 rays; a real HDL-32E revolution in a street gives a few tens of thousands of returns.
    EXPECT_GT(s.cloud.size(), 20000u) << "scan " << k;
    EXPECT_LT(s.cloud.size(), 57600u) << "scan " << k;
    EXPECT_EQ(s.labels.size(), s.cloud.size());
    EXPECT_EQ(s.cloud.intensity.size(), s.cloud.size());
  }
}

TEST(SimLidar, RingsRangesAndIntensity) {
  const Scan s = scan_of(fx().plan, fx().caster, fx().cfg, 1, 3);
  const auto& el = fx().cfg.sensor.elevations_deg;
  std::vector<int> per_beam(el.size(), 0);
  int ground = 0;
  for (std::size_t i = 0; i < s.cloud.size(); ++i) {
    const Eigen::Vector3f& p = s.cloud.xyz[i];
    ASSERT_TRUE(p.allFinite());
    const double r = p.cast<double>().norm();
    EXPECT_GE(r, fx().cfg.sensor.min_range);
    EXPECT_LE(r, fx().cfg.sensor.max_range);
    const double e = std::atan2(p.z(), std::hypot(p.x(), p.y())) * 180.0 / M_PI;
    const auto it =
        std::min_element(el.begin(), el.end(), [&](double a, double b) { return std::abs(a - e) < std::abs(b - e); });
    ASSERT_LT(std::abs(*it - e), 0.01) << "elevation " << e << " is on no beam";
    ++per_beam[static_cast<std::size_t>(it - el.begin())];
    EXPECT_GE(s.cloud.intensity[i], 0.f);
    EXPECT_LE(s.cloud.intensity[i], 1.f);
    ground += s.labels[i].cls == static_cast<uint16_t>(PointClass::kGround);
  }
  // Every downward beam sees the ground all around (dropouts and occluders aside).
  for (std::size_t b = 0; b < el.size(); ++b)
    if (el[b] < -5) {
      EXPECT_GT(per_beam[b], 1000) << "beam " << b;
    }
  EXPECT_GT(ground, 10000);
}

TEST(SimLidar, NoiseDropoutsAndIntensityVary) {
  const Scan s = scan_of(fx().plan, fx().caster, fx().cfg, 0, 2);
  GenConfig clean = fx().cfg;
  clean.sensor.range_noise = 0;
  clean.sensor.dropout = 0;
  const Scan c = scan_of(fx().plan, fx().caster, clean, 0, 2);
  EXPECT_GT(c.cloud.size(), s.cloud.size());  // dropouts lose returns
  double mn = 1, mx = 0;
  for (float v : s.cloud.intensity) mn = std::min<double>(mn, v), mx = std::max<double>(mx, v);
  EXPECT_GT(mx - mn, 0.5);  // materials and incidence angles spread the intensities
}

TEST(SimLidar, SameResultForAnyThreadCount) {
#ifdef _OPENMP
  const int before = omp_get_max_threads();
  omp_set_num_threads(1);
  const Scan a = scan_of(fx().plan, fx().caster, fx().cfg, 2, 4);
  omp_set_num_threads(3);
  const Scan b = scan_of(fx().plan, fx().caster, fx().cfg, 2, 4);
  omp_set_num_threads(before);
  expect_same_scan(a, b);
#else
  GTEST_SKIP() << "built without OpenMP";
#endif
}

TEST(SimLidar, OtherSensorPresetsScan) {
  for (const char* name : {"vlp16", "hdl64"}) {
    GenConfig cfg = fx().cfg;
    cfg.sensor = sensor_preset(name);
    cfg.sensor.az_res_deg = 0.4;
    const Scan s = scan_of(fx().plan, fx().caster, cfg, 0, 1);
    const auto& el = cfg.sensor.elevations_deg;
    std::vector<int> per_beam(el.size(), 0);
    for (const auto& p : s.cloud.xyz) {
      const double e = std::atan2(p.z(), std::hypot(p.x(), p.y())) * 180.0 / M_PI;
      const auto it =
          std::min_element(el.begin(), el.end(), [&](double a, double b) { return std::abs(a - e) < std::abs(b - e); });
      ASSERT_LT(std::abs(*it - e), 0.01) << name;
      ++per_beam[static_cast<std::size_t>(it - el.begin())];
    }
    const int lit = static_cast<int>(std::count_if(per_beam.begin(), per_beam.end(), [](int n) { return n > 50; }));
    EXPECT_GE(lit, cfg.sensor.beams() * 3 / 4) << name;
    EXPECT_GT(s.cloud.size(), static_cast<std::size_t>(cfg.sensor.beams()) * cfg.sensor.az_steps() / 3) << name;
  }
}
