// Output on disk: the native layout read by reloc::load_dataset, byte-identical regeneration,
// and no manifest after an interrupted run.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "reloc/io/cloud_io.hpp"
#include "reloc/io/dataset.hpp"
#include "sim_test_util.hpp"

using namespace reloc;
using namespace reloc::sim;
namespace fs = std::filesystem;

namespace {
GenConfig small(const std::string& out) {
  GenConfig c = preset_config("tiny");
  c.scans = 4;
  c.progress = false;
  c.out = out;
  return c;
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}
}  // namespace

TEST(SimDataset, NativeLayoutReadableByCommon) {
  const std::string out = reloc::sim::testing::temp_dir("layout");
  GenConfig cfg = small(out);
  cfg.test = 2;
  const auto manifest = generate_dataset(cfg);
  const Dataset ds = load_dataset(out);
  ASSERT_EQ(ds.sequences.size(), 4u);
  EXPECT_EQ(ds.with_role("train").size(), 2u);
  EXPECT_EQ(ds.with_role("test").size(), 2u);
  EXPECT_EQ(ds.manifest.at("seed").get<uint64_t>(), cfg.seed);
  EXPECT_EQ(ds.manifest.at("sensor").at("model"), "HDL-32E");
  EXPECT_EQ(ds.manifest.at("sensor").at("beams"), 32);
  EXPECT_TRUE(ds.manifest.at("world").contains("bounds"));
  for (const Sequence& s : ds.sequences) {
    ASSERT_EQ(s.size(), 4u) << s.name;
    ASSERT_EQ(s.T_world_lidar.size(), 4u);
    ASSERT_EQ(s.times.size(), 4u);
    for (std::size_t k = 0; k < s.size(); ++k) {
      const PointCloud c = s.scan(k);
      const auto labels =
          read_labels((fs::path(out) / s.name / "labels" / fs::path(s.scan_paths[k]).stem()).string() + ".label");
      EXPECT_GT(c.size(), 5000u);
      EXPECT_EQ(labels.size(), c.size());
    }
  }
  // Poses read back equal the generated ones (KITTI text keeps enough digits).
  const Plan plan = make_plan(cfg);
  const Sequence& s0 = ds.sequence("train_00");
  for (std::size_t k = 0; k < 4; ++k)
    EXPECT_LT((s0.T_world_lidar[k].translation() - plan.drives[0].T_world_lidar[k].translation()).norm(), 1e-4);
  fs::remove_all(out);
}

TEST(SimDataset, SameSeedByteIdenticalOtherSeedDifferent) {
  const std::string a = reloc::sim::testing::temp_dir("det_a"), b = reloc::sim::testing::temp_dir("det_b"),
                    c = reloc::sim::testing::temp_dir("det_c");
  generate_dataset(small(a));
  generate_dataset(small(b));
  GenConfig other = small(c);
  other.seed = 2;
  generate_dataset(other);
  int files = 0;
  for (const auto& e : fs::recursive_directory_iterator(a)) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), a);
    ASSERT_TRUE(fs::exists(fs::path(b) / rel)) << rel;
    ASSERT_EQ(slurp(e.path()), slurp(fs::path(b) / rel)) << rel << " differs between two runs";
    ++files;
  }
  EXPECT_EQ(files, 1 + 3 * (3 + 2 * 4));  // manifest + per sequence poses, times, odometry, 4 bins, 4 labels
  EXPECT_NE(slurp(fs::path(a) / "train_00" / "velodyne" / "000000.bin"),
            slurp(fs::path(c) / "train_00" / "velodyne" / "000000.bin"));
  EXPECT_NE(slurp(fs::path(a) / "train_00" / "odometry.txt"), slurp(fs::path(c) / "train_00" / "odometry.txt"));
  for (const auto& d : {a, b, c}) fs::remove_all(d);
}

TEST(SimDataset, InterruptedRunLeavesNoManifest) {
  const std::string out = reloc::sim::testing::temp_dir("interrupt");
  GenConfig cfg = small(out);
  generate_dataset(cfg);
  ASSERT_TRUE(fs::exists(fs::path(out) / "dataset.json"));
  // Re-running into the same directory and stopping half-way must not leave the old manifest.
  EXPECT_THROW(generate_dataset(cfg, [](long done, long) { return done < 5; }), std::runtime_error);
  EXPECT_FALSE(fs::exists(fs::path(out) / "dataset.json"));
  EXPECT_THROW(load_dataset(out), std::exception);
  // A shorter run into the same directory leaves no stale scans behind.
  cfg.scans = 2;
  generate_dataset(cfg);
  const Dataset ds = load_dataset(out);
  for (const Sequence& s : ds.sequences) {
    EXPECT_EQ(s.size(), 2u);
    EXPECT_EQ(std::distance(fs::directory_iterator(fs::path(out) / s.name / "velodyne"), fs::directory_iterator{}), 2);
  }
  fs::remove_all(out);
}

TEST(SimDataset, RejectsBadConfigs) {
  GenConfig c = small(reloc::sim::testing::temp_dir("bad"));
  c.scans = 0;
  EXPECT_THROW(generate_dataset(c), std::invalid_argument);
  c = small(c.out);
  c.train = -1;
  EXPECT_THROW(validate(c), std::invalid_argument);
  c = small(c.out);
  c.sensor.az_res_deg = 0;
  EXPECT_THROW(validate(c), std::invalid_argument);
  EXPECT_THROW(preset_config("huge"), std::invalid_argument);
  fs::remove_all(c.out);
}
