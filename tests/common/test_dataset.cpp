#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "reloc/io/dataset.hpp"
#include "reloc/io/io_error.hpp"
#include "test_util.hpp"

using namespace reloc;
namespace fs = std::filesystem;

namespace {

using Poses = std::vector<Pose, Eigen::aligned_allocator<Pose>>;

// Writes a native sequence of n scans (3 points each) under root/name.
Poses write_sequence(const fs::path& root, const std::string& name, int n) {
  fs::create_directories(root / name / "velodyne");
  Poses poses;
  std::vector<double> times;
  for (int i = 0; i < n; ++i) {
    PointCloud c;
    c.push_back({float(i), 0, 0}, 1);
    c.push_back({0, float(i), 0}, 2);
    c.push_back({0, 0, float(i)}, 3);
    char buf[32];
    std::snprintf(buf, sizeof buf, "%06d.bin", i);
    write_kitti_bin((root / name / "velodyne" / buf).string(), c);
    poses.push_back(
        make_pose(Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d::UnitZ())), {double(i), 2.0 * i, 0.5}));
    times.push_back(0.1 * i);
  }
  write_kitti_poses((root / name / "poses.txt").string(), poses);
  write_times((root / name / "times.txt").string(), times);
  return poses;
}

void write_text(const fs::path& p, const std::string& s) { std::ofstream(p) << s; }

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const IoError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Dataset, NativeRoundTrip) {
  test::TempDir d;
  const Poses p = write_sequence(d.path(), "seq_a", 4);
  write_sequence(d.path(), "seq_b", 2);
  write_manifest(
      d.str(),
      {{"name", "unit"},
       {"sequences", {{{"name", "seq_a"}, {"role", "train"}, {"scans", 4}}, {{"name", "seq_b"}, {"role", "test"}}}}});
  const Dataset ds = load_dataset(d.str());
  EXPECT_EQ(ds.name, "unit");
  ASSERT_EQ(ds.sequences.size(), 2u);
  EXPECT_EQ(ds.with_role("test").size(), 1u);
  const Sequence& a = ds.sequence("seq_a");
  ASSERT_EQ(a.size(), 4u);
  EXPECT_TRUE(a.T_world_lidar[3].isApprox(p[3], 1e-8));
  EXPECT_NEAR(a.times[2], 0.2, 1e-12);
  EXPECT_TRUE(a.scan(3).xyz[0].isApprox(Eigen::Vector3f(3, 0, 0)));
  EXPECT_THROW(ds.sequence("nope"), std::out_of_range);
}

TEST(Dataset, PoseFileErrorsNameFileAndLine) {
  test::TempDir d;
  write_text(d.path() / "cols.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1\n");
  EXPECT_NE(error_of([&] { read_kitti_poses(d.str("cols.txt")); }).find("cols.txt:2"), std::string::npos);
  write_text(d.path() / "nan.txt", "1 0 0 0 0 1 0 0 0 0 1 nan\n");
  EXPECT_NE(error_of([&] { read_kitti_poses(d.str("nan.txt")); }).find("nan.txt:1: non-finite"), std::string::npos);
  write_text(d.path() / "word.txt", "1 0 0 x 0 1 0 0 0 0 1 0\n");
  EXPECT_NE(error_of([&] { read_kitti_poses(d.str("word.txt")); }).find("word.txt:1"), std::string::npos);
}

TEST(Dataset, MismatchedCountsAndMissingDirsFail) {
  test::TempDir d;
  write_sequence(d.path(), "s", 3);
  fs::remove(d.path() / "s" / "velodyne" / "000002.bin");
  EXPECT_NE(error_of([&] { load_native_sequence(d.str("s"), "s", "train"); }).find("3 poses for 2 scans"),
            std::string::npos);
  EXPECT_NE(error_of([&] { load_native_sequence(d.str("none"), "none", "train"); }).find("does not exist"),
            std::string::npos);
  EXPECT_THROW(load_dataset(d.str("none")), IoError);
  // manifest claiming a sequence with a wrong scan count
  write_sequence(d.path(), "ok", 2);
  write_manifest(d.str(), {{"sequences", {{{"name", "ok"}, {"role", "train"}, {"scans", 5}}}}});
  EXPECT_NE(error_of([&] { load_dataset(d.str()); }).find("declares 5 scans"), std::string::npos);
  write_manifest(d.str(), {{"sequences", {{{"name", "../ok"}}}}});
  EXPECT_THROW(load_dataset(d.str()), IoError);
  write_text(d.path() / "dataset.json", "{\n \"sequences\": [\n oops ]}");
  EXPECT_NE(error_of([&] { load_dataset(d.str()); }).find("dataset.json:3"), std::string::npos);
}

TEST(Dataset, NcltNearestTimestampDropsNanRows) {
  test::TempDir d;
  fs::create_directories(d.path() / "2012-01-22" / "velodyne_sync");
  PointCloud c;
  c.push_back({1, 2, 3}, 4);
  for (long long ts : {1000000LL, 2000000LL, 3000000LL})
    write_nclt_bin((d.path() / "2012-01-22" / "velodyne_sync" / (std::to_string(ts) + ".bin")).string(), c);
  write_text(d.path() / "gt.csv",
             "1000010,1,2,3,0,0,0\n"
             "1999000,nan,nan,nan,nan,nan,nan\n"
             "2990000,5,6,7,0,0,1.5707963267948966\n");
  const Sequence s = load_nclt_sequence(d.str("2012-01-22"), d.str("gt.csv"), "test");
  ASSERT_EQ(s.size(), 2u);  // the scan at t=2 s matched the NaN row and was dropped
  EXPECT_NEAR(s.T_world_lidar[0].translation().x(), 1.0, 1e-12);
  EXPECT_NEAR(s.T_world_lidar[1].translation().z(), 7.0, 1e-12);
  EXPECT_TRUE((s.T_world_lidar[1].linear() * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY(), 1e-9));
  EXPECT_EQ(s.name, "2012-01-22");
  EXPECT_NEAR(s.scan(0).xyz[0].x(), 1.f, 0.003f);
  write_text(d.path() / "bad.csv", "1000010,1,2,3,0,0\n");
  EXPECT_NE(error_of([&] { load_nclt_sequence(d.str("2012-01-22"), d.str("bad.csv"), "test"); }).find("bad.csv:1"),
            std::string::npos);
}

TEST(Dataset, OxfordPoseCsv) {
  test::TempDir d;
  fs::create_directories(d.path() / "2019-01-11" / "velodyne_left");
  PointCloud c;
  c.push_back({1, 2, 3}, 4);
  write_oxford_bin((d.path() / "2019-01-11" / "velodyne_left" / "1547215000000000.bin").string(), c);
  write_text(d.path() / "poses.csv", "timestamp,x,y,z,qx,qy,qz,qw\n1547215000010000,10,20,30,0,0,0,1\n");
  const Sequence s = load_oxford_sequence(d.str("2019-01-11"), d.str("poses.csv"), "train");
  ASSERT_EQ(s.size(), 1u);
  EXPECT_NEAR(s.T_world_lidar[0].translation().y(), 20.0, 1e-12);
  EXPECT_TRUE(s.scan(0).xyz[0].isApprox(Eigen::Vector3f(1, 2, 3)));
}

TEST(Dataset, OdometryRoundTripsAndItsErrorsNameFileAndLine) {
  test::TempDir d;
  write_sequence(d.path(), "s", 3);
  std::vector<OdometryStep> steps(3);
  steps[1].T_prev_curr =
      make_pose(Eigen::Quaterniond(Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitZ())), {1.0, 0.1, 0});
  steps[1].covariance.diagonal() << 1e-6, 1e-6, 1e-6, 0.01, 0.01, 0.01;
  steps[2] = steps[1];
  write_odometry(d.str("s/odometry.txt"), steps, "unit test");
  const Sequence s = load_native_sequence(d.str("s"), "s", "test");
  ASSERT_EQ(s.odometry.size(), 3u);
  EXPECT_TRUE(s.odometry[0].T_prev_curr.isApprox(Eigen::Isometry3d::Identity()));
  EXPECT_TRUE(s.odometry[2].T_prev_curr.isApprox(steps[2].T_prev_curr, 1e-8));
  EXPECT_NEAR(s.odometry[1].covariance(4, 4), 0.01, 1e-9);
  EXPECT_NEAR(s.odometry[1].covariance(1, 1), 1e-6, 1e-12);

  write_text(d.path() / "s" / "odometry.txt", "# header\n1 0 0 0 0 1 0 0 0 0 1 0 0 0\n");
  EXPECT_NE(error_of([&] { load_native_sequence(d.str("s"), "s", "test"); }).find("1 odometry steps for 3 scans"),
            std::string::npos);
  write_text(d.path() / "o.txt", "1 0 0 0 0 1 0 0 0 0 1 0 0.1\n");
  EXPECT_NE(error_of([&] { read_odometry(d.str("o.txt")); }).find("o.txt:1: expected 14 numbers"), std::string::npos);
  write_text(d.path() / "o.txt", "# a\n1 0 0 0 0 1 0 0 0 0 1 0 0.1 -1\n");
  EXPECT_NE(error_of([&] { read_odometry(d.str("o.txt")); }).find("o.txt:2: negative"), std::string::npos);
  write_text(d.path() / "o.txt", "1 0 0 0 0 1 0 0 0 0 1 inf 0.1 0.1\n");
  EXPECT_NE(error_of([&] { read_odometry(d.str("o.txt")); }).find("non-finite"), std::string::npos);
}
