// The trainer's scene geometry: the auto rule gives a small site scanned by a hand-held
// solid-state sensor a finer voxel (and tighter thresholds) than a street scanned by a spinning
// LiDAR, within the clamp; the config field is strict. Synthetic ray-cast scans, no torch.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>

#include "reloc/io/cloud_io.hpp"
#include "reloc/trainer/job_config.hpp"
#include "scene_geometry.hpp"
#include "test_util.hpp"

namespace reloc::trainer {
namespace {

using nlohmann::json;
constexpr double kPi = 3.14159265358979323846;

// Distance along unit ray d from o to the first of the axis-aligned planes p[axis] = value
// (only those in front); infinity if none within max_range.
struct Plane {
  int axis;
  double value;
};
double cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const std::vector<Plane>& planes, double max_range) {
  double best = INFINITY;
  for (const Plane& p : planes) {
    if (std::abs(d[p.axis]) < 1e-9) continue;
    const double t = (p.value - o[p.axis]) / d[p.axis];
    if (t > 0.1 && t < best) best = t;
  }
  return best <= max_range ? best : INFINITY;
}

// Hand-held solid-state sensor in a 15 m x 15 m x 3 m room: ~5k points in a 70 deg cone, the
// walker moving a few metres and turning.
void small_site(std::vector<std::vector<Eigen::Vector3f>>& scans, std::vector<Eigen::Vector3d>& pos) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(0, 1);
  const std::vector<Plane> room{{0, 0.0}, {0, 15.0}, {1, 0.0}, {1, 15.0}, {2, 0.0}, {2, 3.0}};
  for (int s = 0; s < 12; ++s) {
    const Eigen::Vector3d o(5 + 0.4 * s, 6 + 0.2 * s, 1.5);
    const double yaw = 0.5 * s;
    std::vector<Eigen::Vector3f> pts;
    for (int i = 0; i < 5000; ++i) {
      // Uniform in a cone of half-angle 35 deg around the heading.
      const double c = 1 - u(rng) * (1 - std::cos(35 * kPi / 180)), sn = std::sqrt(1 - c * c), a = 2 * kPi * u(rng);
      const Eigen::Vector3d local(c, sn * std::cos(a), sn * std::sin(a));
      const Eigen::Vector3d d = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * local;
      const double t = cast(o, d, room, 40);
      if (std::isfinite(t)) pts.push_back((t * local).cast<float>());  // LiDAR frame
    }
    scans.push_back(std::move(pts));
    pos.push_back(o);
  }
}

// Car-mounted spinning LiDAR (64 beams, -24.8..+2 deg) on a 20 m wide street with facades, 80 m
// range, driving 100 m.
void street(std::vector<std::vector<Eigen::Vector3f>>& scans, std::vector<Eigen::Vector3d>& pos) {
  const std::vector<Plane> world{{2, 0.0}, {1, -10.0}, {1, 10.0}};
  for (int s = 0; s < 12; ++s) {
    const Eigen::Vector3d o(9.0 * s, 1.0, 1.7);
    std::vector<Eigen::Vector3f> pts;
    for (int b = 0; b < 64; ++b) {
      const double e = (-24.8 + 26.8 * b / 63.0) * kPi / 180;
      for (int k = 0; k < 600; ++k) {
        const double a = 2 * kPi * k / 600;
        const Eigen::Vector3d d(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e));
        const double t = cast(o, d, world, 80);
        if (std::isfinite(t)) pts.push_back((t * d).cast<float>());
      }
    }
    scans.push_back(std::move(pts));
    pos.push_back(o);
  }
}

TEST(SceneGeometry, SmallDenseSiteGetsAFinerVoxelThanAStreetWithinTheClamp) {
  const SceneGeometryRule rule;
  std::vector<std::vector<Eigen::Vector3f>> room_scans, street_scans;
  std::vector<Eigen::Vector3d> room_pos, street_pos;
  small_site(room_scans, room_pos);
  street(street_scans, street_pos);
  const SceneGeometry a = choose_scene_geometry(room_scans, room_pos, rule);
  const SceneGeometry b = choose_scene_geometry(street_scans, street_pos, rule);
  std::printf("room:   %s\nstreet: %s\n", a.to_json().dump().c_str(), b.to_json().dump().c_str());
  EXPECT_EQ(a.mode, "auto");
  EXPECT_EQ(a.limited_by, "min_voxel");  // its 5k points give < 1,000 cells even there
  EXPECT_LT(a.voxel_size, b.voxel_size);
  for (const SceneGeometry* g : {&a, &b}) {
    EXPECT_GE(g->voxel_size, rule.min_voxel);
    EXPECT_LE(g->voxel_size, rule.max_voxel);
    // Thresholds follow the stride-8 cell, as 2 m = 8 x 0.25 m does for the fixed profiles.
    EXPECT_FLOAT_EQ(static_cast<float>(g->cell_size), 8 * g->voxel_size);
    EXPECT_DOUBLE_EQ(g->sc2pcr_d_thre, g->cell_size);
    EXPECT_DOUBLE_EQ(g->sc2pcr_inlier_threshold, g->cell_size);
    EXPECT_DOUBLE_EQ(g->ransac_inlier_threshold, g->cell_size);
    // Enough cells per scan, unless the clamp stopped the search.
    if (g->limited_by != "min_voxel") {
      EXPECT_GE(g->median_cells, std::min<double>(rule.target_cells, g->median_points / rule.points_per_cell));
    }
    EXPECT_EQ(g->median_cells, [&] {
      std::vector<int> n;
      for (const auto& s : g == &a ? room_scans : street_scans) n.push_back(stride8_cells(s, g->voxel_size));
      std::nth_element(n.begin(), n.begin() + long(n.size() / 2), n.end());
      return double(n[n.size() / 2]);
    }());
  }
  // A street stays near today's fixed 0.25 m; a room is well below it.
  EXPECT_GE(b.voxel_size, 0.15f);
  EXPECT_LE(a.voxel_size, 0.1f);
  EXPECT_LT(a.p90_range, b.p90_range);
  EXPECT_LT(a.median_points, b.median_points);

  // The clamp holds for extreme inputs: a scan of a few points at 1 km, and a 0.5 m cube.
  const std::vector<Eigen::Vector3d> origin{Eigen::Vector3d::Zero()};
  std::vector<std::vector<Eigen::Vector3f>> far(1);
  far[0] = {Eigen::Vector3f(1000, 0, 0), Eigen::Vector3f(0, 1000, 0), Eigen::Vector3f(-1000, 5, 3)};
  EXPECT_FLOAT_EQ(choose_scene_geometry(far, origin, rule).voxel_size, rule.max_voxel);
  std::vector<std::vector<Eigen::Vector3f>> tiny(1);
  for (int i = 0; i < 2000; ++i)
    tiny[0].emplace_back(0.5f * (i % 10) / 10, 0.5f * (i / 10 % 10) / 10, 0.5f * (i / 100) / 20);
  EXPECT_FLOAT_EQ(choose_scene_geometry(tiny, origin, rule).voxel_size, rule.min_voxel);
  EXPECT_THROW(choose_scene_geometry(std::vector<std::vector<Eigen::Vector3f>>(1), {}, rule), std::invalid_argument);
}

// Real car-mounted HDL-64 scans (shared data, no poses) choose about today's fixed 0.25 m.
TEST(SceneGeometry, RealStreetScansStayNearTheFixedSize) {
  std::vector<std::vector<Eigen::Vector3f>> scans;
  for (int i = 0; i < 8; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%010d.pcd", i * 2);
    const auto path = std::filesystem::path(test::shared_data()) / "kitti-raw-hdl64" / name;
    if (std::filesystem::exists(path)) scans.push_back(read_pcd(path.string()).xyz);
  }
  if (scans.empty()) GTEST_SKIP() << "no kitti-raw-hdl64 in " << test::shared_data();
  const SceneGeometry g = choose_scene_geometry(scans, {Eigen::Vector3d::Zero()});
  std::printf("kitti: %s\n", g.to_json().dump().c_str());
  EXPECT_GE(g.voxel_size, 0.15f);
  EXPECT_LE(g.voxel_size, 0.35f);
}

TEST(SceneGeometry, ConfigFieldIsStrictAndFixedByDefault) {
  for (const char* p : {"cpu", "tiny", "paper"}) {
    const JobConfig c = JobConfig::defaults(p);
    EXPECT_EQ(c.scene_geometry, SceneGeometryMode::kFixed) << p;
    EXPECT_FLOAT_EQ(c.voxel_size, 0.25f) << p;
  }
  const JobConfig a = JobConfig::from_json(json{{"scene_geometry", "auto"}});
  EXPECT_EQ(a.scene_geometry, SceneGeometryMode::kAuto);
  EXPECT_EQ(a.to_json().at("scene_geometry"), "auto");
  EXPECT_EQ(JobConfig::from_json(a.to_json()).to_json(), a.to_json());
  try {
    JobConfig::from_json(json{{"scene_geometry", "adaptive"}});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("scene_geometry must be fixed or auto"), std::string::npos) << e.what();
  }
  EXPECT_THROW(JobConfig::from_json(json{{"scene_geometry", 1}}), std::invalid_argument);
}

}  // namespace
}  // namespace reloc::trainer
