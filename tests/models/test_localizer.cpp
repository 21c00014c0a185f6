// The Localizer end to end on a synthetic scan with a random tiny model: results and timings are
// filled, batching equals one-by-one, bad input gives ok=false with an error, reloads are atomic.
#include <gtest/gtest.h>

#include <filesystem>
#include <cstdio>
#include <fstream>
#include <functional>
#include <random>

#include "reloc/models/bundle.hpp"
#include "reloc/models/localizer.hpp"
#include "reloc/models/model_io.hpp"

using namespace reloc;

namespace {

PointCloud street_scan(unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  PointCloud c;
  for (int i = 0; i < 12000; ++i) {
    const float r = 3.f + 35.f * std::abs(u(rng)), a = 3.14159f * u(rng);
    c.push_back({r * std::cos(a), r * std::sin(a), -1.7f + 0.03f * u(rng)}, 0.f);  // ground
  }
  for (int i = 0; i < 6000; ++i) {
    c.push_back({30.f * u(rng), 9.f + 0.05f * u(rng), -1.7f + 4.f * (u(rng) + 1.f)}, 0.f);  // facade
    c.push_back({-6.f + 0.05f * u(rng), 30.f * u(rng), -1.7f + 3.f * (u(rng) + 1.f)}, 0.f);
  }
  return c;
}

struct Fixture : ::testing::Test {
  void SetUp() override {
    dir = (std::filesystem::temp_directory_path() / ("reloc_loc_" + std::to_string(::getpid()))).string();
    paths = models::init_random_bundles(models::Profile::builtin("tiny"), dir, "town", 5);
    models::init_random_bundles(models::Profile::builtin("tiny"), dir + "/b", "village", 6);
    LocalizerOptions o;
    o.threads = 1;  // robust timing when the machine is shared
    loc = Localizer::open(paths.backbone, o);
    loc->load_scene(paths.scene);
  }
  void TearDown() override { std::filesystem::remove_all(dir); }
  std::string dir;
  models::InitPaths paths;
  std::unique_ptr<Localizer> loc;
};

}  // namespace

TEST_F(Fixture, EndToEndFillsResultAndTimings) {
  const PointCloud scan = street_scan(1);
  const auto res = loc->localize({{"town", &scan}}, true);
  ASSERT_EQ(res.size(), 1u);
  const LocalizeResult& r = res[0];
  EXPECT_EQ(r.num_points, int(scan.size()));
  EXPECT_GT(r.num_voxels, 1000);
  EXPECT_GT(r.num_correspondences, 10);
  EXPECT_EQ(r.corr_lidar.size(), std::size_t(r.num_correspondences));
  EXPECT_EQ(r.corr_world.size(), std::size_t(r.num_correspondences));
  EXPECT_EQ(r.solve.num_correspondences, r.num_correspondences);
  EXPECT_GT(r.timings.voxelize_ms, 0);
  EXPECT_GT(r.timings.backbone_ms, 0);
  EXPECT_GT(r.timings.global_ms, 0);
  EXPECT_GT(r.timings.lfe_ms, 0);
  EXPECT_GT(r.timings.regressor_ms, 0);
  EXPECT_GT(r.timings.solver_ms, 0);
  EXPECT_GE(r.timings.total_ms, r.timings.backbone_ms + r.timings.solver_ms);
  EXPECT_EQ(r.model_version, "random-seed-5");
  std::printf(
      "voxels %d cells %d: voxelize %.1f backbone %.1f global %.1f lfe %.1f regressor %.1f solver %.1f total %.1f ms\n",
      r.num_voxels, r.num_correspondences, r.timings.voxelize_ms, r.timings.backbone_ms, r.timings.global_ms,
      r.timings.lfe_ms, r.timings.regressor_ms, r.timings.solver_ms, r.timings.total_ms);
  // An untrained model may or may not give a valid pose; either way the result is self-consistent.
  EXPECT_EQ(r.ok, r.solve.valid);
  EXPECT_EQ(r.status, r.ok ? LocalizeStatus::kOk : LocalizeStatus::kNoPose) << localize_status_name(r.status);
  if (!r.ok) {
    EXPECT_FALSE(r.error.empty());
  }
}

TEST_F(Fixture, BatchOfScenesEqualsOneByOne) {
  loc->load_scene(dir + "/b/village.safetensors");
  EXPECT_EQ(loc->scenes().size(), 2u);
  const PointCloud a = street_scan(2), b = street_scan(3);
  const auto batch = loc->localize({{"town", &a}, {"village", &b}, {"town", &b}}, true);
  const auto one_a = loc->localize({{"town", &a}}, true);
  const auto one_b = loc->localize({{"village", &b}}, true);
  ASSERT_EQ(batch.size(), 3u);
  auto same = [](const LocalizeResult& x, const LocalizeResult& y) {
    ASSERT_EQ(x.corr_world.size(), y.corr_world.size());
    for (std::size_t i = 0; i < x.corr_world.size(); ++i)
      ASSERT_LT((x.corr_world[i] - y.corr_world[i]).norm(), 1e-3f) << i;
  };
  same(batch[0], one_a[0]);
  same(batch[1], one_b[0]);
  EXPECT_EQ(batch[1].scene, "village");
  // Same scan, different scene models: different predictions.
  EXPECT_GT((batch[1].corr_world[0] - batch[2].corr_world[0]).norm(), 1e-4f);
}

// max_cells: the regressor sees that many evenly spread cells, each predicted exactly as in the
// full pass (the LFE still attends over every cell); a batch mixing capped and small scans works.
TEST_F(Fixture, MaxCellsKeepsEvenlySpreadCellsWithTheirFullPassPredictions) {
  const PointCloud scan = street_scan(7);
  const auto full = loc->localize({{"town", &scan}}, true);
  const int n = full[0].num_correspondences;
  ASSERT_GT(n, 40);
  LocalizerOptions o;
  o.threads = 1;
  o.max_cells = n / 3;
  auto capped = Localizer::open(paths.backbone, o);
  capped->load_scene(paths.scene);
  PointCloud small;  // a sparser scan in the same batch: capped only if it has more cells
  for (std::size_t i = 0; i < scan.size(); i += 9) small.push_back(scan.xyz[i], 0.f);
  const auto res = capped->localize({{"town", &scan}, {"town", &small}}, true);
  const LocalizeResult& r = res[0];
  ASSERT_EQ(r.num_correspondences, n / 3);
  ASSERT_EQ(r.corr_world.size(), std::size_t(n / 3));
  for (int i = 0; i < n / 3; ++i) {
    const std::size_t j = std::size_t(int64_t(i) * n / (n / 3));
    ASSERT_LT((r.corr_lidar[i] - full[0].corr_lidar[j]).norm(), 1e-5f) << i;
    ASSERT_LT((r.corr_world[i] - full[0].corr_world[j]).norm(), 1e-3f) << i;
  }
  const auto small_full = loc->localize({{"town", &small}}, true);
  EXPECT_EQ(res[1].num_correspondences, std::min(small_full[0].num_correspondences, n / 3));
  o.max_cells = -2;
  EXPECT_THROW(Localizer::open(paths.backbone, o), std::invalid_argument);
  EXPECT_EQ(models::Profile::builtin("cpu").max_cells, 512);
  EXPECT_EQ(models::Profile::from_json(models::Profile::builtin("cpu").to_json()).max_cells, 512);
}

TEST_F(Fixture, BadInputGivesAnErrorNotACrash) {
  const PointCloud empty;
  PointCloud one;
  one.push_back({1.f, 2.f, 3.f});
  PointCloud nan;
  nan.push_back({std::nanf(""), 0.f, 0.f});
  const PointCloud good = street_scan(4);
  const auto res = loc->localize(
      {{"town", &empty}, {"town", &one}, {"nowhere", &good}, {"town", nullptr}, {"town", &nan}, {"town", &good}});
  ASSERT_EQ(res.size(), 6u);
  for (int i = 0; i < 5; ++i) {
    EXPECT_FALSE(res[i].ok) << i;
    EXPECT_FALSE(res[i].error.empty()) << i;
  }
  EXPECT_NE(res[2].error.find("unknown scene"), std::string::npos) << res[2].error;
  // The status says whose fault it is, so a server need not guess from the counts.
  for (int i : {0, 1, 3, 4})
    EXPECT_EQ(res[i].status, LocalizeStatus::kBadInput) << i << ": " << localize_status_name(res[i].status);
  EXPECT_EQ(res[2].status, LocalizeStatus::kUnknownScene) << localize_status_name(res[2].status);
  EXPECT_GT(res[5].num_correspondences, 0);  // the good query in the same batch still ran
  EXPECT_TRUE(res[5].status == LocalizeStatus::kOk || res[5].status == LocalizeStatus::kNoPose)
      << localize_status_name(res[5].status);
  EXPECT_TRUE(loc->localize({}).empty());
}

TEST_F(Fixture, FailedReloadKeepsTheOldModel) {
  const SceneInfo before = loc->scene_info("town");
  const std::string bad = dir + "/town_bad.safetensors";
  std::ofstream(bad, std::ios::binary) << "garbage";
  EXPECT_THROW(loc->load_scene(bad), BundleError);
  EXPECT_EQ(loc->scene_info("town").version, before.version);
  EXPECT_THROW(loc->scene_info("nowhere"), std::out_of_range);
  // A successful reload replaces it.
  models::init_random_bundles(models::Profile::builtin("tiny"), dir + "/c", "town", 9);
  EXPECT_EQ(loc->load_scene(dir + "/c/town.safetensors").version, "random-seed-9");
  EXPECT_EQ(loc->scene_info("town").version, "random-seed-9");
  EXPECT_GT(loc->backbone_bytes(), 0u);
}

TEST(Localizer, OpenRejectsBadBundleAndDevice) {
  EXPECT_THROW(Localizer::open("/nonexistent/backbone.safetensors"), BundleError);
  LocalizerOptions o;
  o.device = "tpu";
  EXPECT_THROW(Localizer::open("/nonexistent", o), std::invalid_argument);
}

// Scene geometry: each scene's queries are voxelized at its own voxel size (one backbone pass for
// a batch mixing sizes) and solved with its own thresholds, unless the options override them.
TEST_F(Fixture, EachSceneUsesItsOwnVoxelSizeAndThresholds) {
  // Same weights as "town", other manifests: "fine" at 0.125 m, "wide" with 50 m thresholds.
  auto variant = [&](const std::string& name, const std::function<void(nlohmann::json&)>& edit) {
    models::SafetensorsFile f = models::read_safetensors(paths.scene);
    nlohmann::json j = nlohmann::json::parse(f.metadata.at("manifest"));
    j["scene"] = name;
    edit(j);
    f.metadata["manifest"] = j.dump();
    const std::string p = dir + "/" + name + ".safetensors";
    models::write_safetensors(p, f);
    return p;
  };
  const std::string fine = variant("fine", [](nlohmann::json& j) { j["voxel_size"] = 0.125; });
  const std::string wide = variant("wide", [](nlohmann::json& j) {
    j["solver"] = {{"sc2pcr_d_thre", 50.0}, {"sc2pcr_inlier_threshold", 50.0}, {"ransac_inlier_threshold", 40.0}};
  });
  const SceneInfo fi = loc->load_scene(fine), wi = loc->load_scene(wide), ti = loc->scene_info("town");
  EXPECT_FLOAT_EQ(fi.voxel_size, 0.125f);
  EXPECT_FLOAT_EQ(ti.voxel_size, 0.25f);
  EXPECT_FLOAT_EQ(wi.voxel_size, 0.25f);
  EXPECT_FALSE(ti.scene_thresholds);  // no thresholds in the bundle: the options' (2 m defaults)
  EXPECT_DOUBLE_EQ(ti.sc2pcr_d_thre, 2.0);
  EXPECT_DOUBLE_EQ(ti.sc2pcr_inlier_threshold, 2.0);
  EXPECT_TRUE(wi.scene_thresholds);
  EXPECT_DOUBLE_EQ(wi.sc2pcr_d_thre, 50.0);
  EXPECT_DOUBLE_EQ(wi.sc2pcr_inlier_threshold, 50.0);
  EXPECT_DOUBLE_EQ(wi.ransac_inlier_threshold, 40.0);

  // One batch, two voxel sizes: per-scene grids, and the same predictions as one by one.
  const PointCloud full = street_scan(11);
  PointCloud scan;  // a third of the points: the LFE's cost grows with the cells squared
  for (std::size_t i = 0; i < full.size(); i += 3) scan.push_back(full.xyz[i], 0.f);
  const auto batch = loc->localize({{"town", &scan}, {"fine", &scan}, {"wide", &scan}}, true);
  ASSERT_EQ(batch.size(), 3u);
  EXPECT_FLOAT_EQ(batch[0].voxel_size, 0.25f);
  EXPECT_FLOAT_EQ(batch[1].voxel_size, 0.125f);
  EXPECT_GT(batch[1].num_voxels, batch[0].num_voxels);
  EXPECT_EQ(batch[2].num_voxels, batch[0].num_voxels);
  const auto alone = loc->localize({{"fine", &scan}}, true);
  ASSERT_EQ(alone[0].corr_world.size(), batch[1].corr_world.size());
  for (std::size_t i = 0; i < alone[0].corr_world.size(); ++i)
    ASSERT_LT((alone[0].corr_world[i] - batch[1].corr_world[i]).norm(), 1e-3f) << i;

  // The scene's thresholds are what its solver ran with: "wide" under default options solves as
  // "town" under options with those thresholds (same weights, same grid, same solver input).
  const LocalizeResult wide_r = loc->localize({{"wide", &scan}})[0];
  const LocalizeResult town_r = loc->localize({{"town", &scan}})[0];
  LocalizerOptions o;
  o.threads = 1;
  o.sc2pcr.d_thre = o.sc2pcr.inlier_threshold = 50.0;
  auto loose = Localizer::open(paths.backbone, o);
  loose->load_scene(paths.scene);
  const LocalizeResult ref = loose->localize({{"town", &scan}})[0];
  EXPECT_EQ(wide_r.solve.valid, ref.solve.valid);
  EXPECT_EQ(wide_r.solve.num_inliers, ref.solve.num_inliers);
  EXPECT_LT((wide_r.solve.T_world_lidar.matrix() - ref.solve.T_world_lidar.matrix()).norm(), 1e-4);

  // override_scene_geometry: the options' thresholds for every scene; the voxel size stays the scene's.
  o = LocalizerOptions();
  o.threads = 1;
  o.override_scene_geometry = true;
  auto overridden = Localizer::open(paths.backbone, o);
  const SceneInfo wo = overridden->load_scene(wide), fo = overridden->load_scene(fine);
  EXPECT_FALSE(wo.scene_thresholds);
  EXPECT_DOUBLE_EQ(wo.sc2pcr_d_thre, 2.0);
  EXPECT_DOUBLE_EQ(wo.ransac_inlier_threshold, 2.0);
  EXPECT_FLOAT_EQ(fo.voxel_size, 0.125f);
  overridden->load_scene(paths.scene);
  const LocalizeResult wr = overridden->localize({{"wide", &scan}})[0];
  EXPECT_EQ(wr.solve.num_inliers, town_r.solve.num_inliers);  // = "town" with the defaults
  EXPECT_LT((wr.solve.T_world_lidar.matrix() - town_r.solve.T_world_lidar.matrix()).norm(), 1e-4);
  std::printf("inliers: 2 m thresholds %d, 50 m thresholds %d of %d\n", town_r.solve.num_inliers,
              wide_r.solve.num_inliers, wide_r.num_correspondences);
  EXPECT_GT(wide_r.solve.num_inliers, town_r.solve.num_inliers);  // untrained: far off at 2 m
}
