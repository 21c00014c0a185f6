#include <gtest/gtest.h>

#include <random>

#include "reloc/mapbase/map_localizer.hpp"
#include "test_util.hpp"

using namespace reloc;

namespace {

// A small static "town": ground plus boxes of varied sizes, sampled densely.
std::vector<Eigen::Vector3f> town(std::mt19937& rng) {
  std::vector<Eigen::Vector3f> pts;
  std::uniform_real_distribution<float> u(0, 1);
  for (float x = -40; x < 40; x += 0.5f)
    for (float y = -40; y < 40; y += 0.5f) pts.push_back({x, y, 0.05f * std::sin(0.2f * x)});
  // Rotated boxes of varied size: no two alike, so the scene has one consistent alignment.
  for (int b = 0; b < 25; ++b) {
    const float cx = -35 + 70 * u(rng), cy = -35 + 70 * u(rng), yaw = 3.14159f * u(rng);
    const float sx = 2 + 6 * u(rng), sy = 2 + 6 * u(rng), h = 2 + 10 * u(rng);
    const Eigen::Matrix2f R = Eigen::Rotation2Df(yaw).toRotationMatrix();
    auto put = [&](float lx, float ly, float z) {
      const Eigen::Vector2f w = Eigen::Vector2f(cx, cy) + R * Eigen::Vector2f(lx, ly);
      pts.push_back({w.x(), w.y(), z});
    };
    for (float z = 0; z < h; z += 0.4f)
      for (float t = 0; t < 1; t += 0.02f) {
        put(sx * t, 0, z);
        put(sx * t, sy, z);
        put(0, sy * t, z);
        put(sx, sy * t, z);
      }
  }
  return pts;
}

}  // namespace

TEST(MapBaseline, LocalizesAScanWithoutPrior) {
  test::TempDir d;
  std::mt19937 rng(5);
  const auto world = town(rng);
  // One training "scan" = the world in a frame at pose T1; the query at T2 sees a 30 m disc.
  using Poses = std::vector<Pose, Eigen::aligned_allocator<Pose>>;
  const Pose T1 = Pose::Identity();
  const Pose T2 = make_pose(Eigen::Quaterniond(Eigen::AngleAxisd(0.8, Eigen::Vector3d::UnitZ())), {5, -3, 0.2});
  std::filesystem::create_directories(d.path() / "train" / "velodyne");
  std::filesystem::create_directories(d.path() / "test" / "velodyne");
  PointCloud train, query;
  for (const auto& w : world) train.push_back(w, 0);
  const Eigen::Isometry3f inv = T2.inverse().cast<float>();
  for (const auto& w : world)
    if ((w - T2.translation().cast<float>()).head<2>().norm() < 30) query.push_back(inv * w, 0);
  write_kitti_bin(d.str("train/velodyne/000000.bin"), train);
  write_kitti_bin(d.str("test/velodyne/000000.bin"), query);
  write_kitti_poses(d.str("train/poses.txt"), Poses{T1});
  write_kitti_poses(d.str("test/poses.txt"), Poses{T2});
  write_manifest(d.str(),
                 {{"sequences", {{{"name", "train"}, {"role", "train"}}, {{"name", "test"}, {"role", "test"}}}}});
  const Dataset ds = load_dataset(d.str());
  mapbase::MapParams p;
  p.map_voxel = p.query_voxel = 0.7f;
  p.ransac_iterations = 10000;
  p.inlier_fraction = 0.5f;
  auto m = mapbase::MapLocalizer::build(ds, p);
  EXPECT_GT(m->map_points(), 1000u);
  m->save(d.str("map.pcd"));
  auto m2 = mapbase::MapLocalizer::load(d.str("map.pcd"), p);
  const auto r = m2->localize(ds.sequence("test").scan(0));
  ASSERT_TRUE(r.valid) << r.reason;
  EXPECT_LT(translation_error(T2, r.T_world_lidar), 0.5);
  EXPECT_LT(rotation_error_deg(T2, r.T_world_lidar), 2.0);
  // Too few points: a clear failure, no crash.
  PointCloud tiny;
  tiny.push_back({1, 2, 3}, 0);
  const auto bad = m2->localize(tiny);
  EXPECT_FALSE(bad.valid);
  EXPECT_FALSE(bad.reason.empty());
}
