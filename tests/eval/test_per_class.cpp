#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <fstream>

#include "reloc/io/io_error.hpp"

#include "eval_test_util.hpp"
#include "reloc/eval/correspondences.hpp"
#include "reloc/eval/per_class.hpp"

using namespace reloc;
using namespace reloc::eval;

namespace {

// A hand-made scan, 0.25 m voxels, stride 8 (2 m cells):
//   cell (0,0,0): 3 ground points + 1 pole point            -> ground, static
//   cell (2,0,0): 2 dynamic moving-car points + 1 building   -> moving_car, dynamic
//   cell (-1,-1,0): 1 vegetation point (negative coordinates)
struct TinyScan {
  PointCloud cloud;
  std::vector<PointLabel> labels;
  TinyScan() {
    auto add = [this](float x, float y, float z, PointClass c, bool dyn) {
      cloud.push_back({x, y, z}, 0.5f);
      labels.push_back({uint16_t(c), uint16_t(dyn ? kLabelDynamicFlag : 0)});
    };
    add(0.5f, 0.5f, 0.5f, PointClass::kGround, false);
    add(0.6f, 0.5f, 0.5f, PointClass::kGround, false);
    add(1.5f, 1.5f, 0.5f, PointClass::kGround, false);
    add(1.0f, 1.0f, 1.0f, PointClass::kPole, false);
    add(4.5f, 0.5f, 0.5f, PointClass::kMovingCar, true);
    add(4.6f, 0.7f, 0.5f, PointClass::kMovingCar, true);
    add(5.5f, 1.5f, 1.5f, PointClass::kBuilding, false);
    add(-0.5f, -0.5f, 0.5f, PointClass::kVegetation, false);
  }
};

Pose gt_pose() {
  return make_pose(Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ())),
                   Eigen::Vector3d(10, 20, 0));
}

// A record whose prediction is off by `err` metres (along world x) from the GT world point.
CorrespondenceRecord rec(const Eigen::Vector3d& cell, double err, bool inlier) {
  CorrespondenceRecord r;
  r.sequence = "s";
  r.index = 0;
  r.cell = cell;
  r.pred = gt_pose() * cell + Eigen::Vector3d(err, 0, 0);
  r.inlier = inlier;
  return r;
}

std::vector<CorrespondenceRecord> records() {
  return {rec({1.0, 1.0, 0.6}, 0.1, true),  rec({0.7, 0.7, 0.5}, 0.3, false),
          rec({2.01, 1.0, 0.5}, 0.2, true),  // just across the face of cell (0,0,0): nearest
          rec({5.0, 1.0, 1.0}, 2.0, false), rec({-0.5, -0.5, 0.5}, 0.5, true),
          rec({50, 50, 50}, 9.0, true)};  // no occupied cell near: unmatched
}

const ClassStats& find(const std::vector<ClassStats>& s, const std::string& name) {
  for (const auto& c : s)
    if (c.name == name) return c;
  throw std::runtime_error("no row " + name);
}

void expect_tiny_stats(const std::vector<ClassStats>& s) {
  ASSERT_EQ(s.size(), 6u);  // ground, vegetation, moving_car, static, dynamic, all
  EXPECT_EQ(s[0].name, "ground");  // class-id order
  EXPECT_EQ(s[1].name, "vegetation");
  EXPECT_EQ(s[2].name, "moving_car");
  EXPECT_EQ(find(s, "ground").count, 3);
  EXPECT_NEAR(find(s, "ground").median_error, 0.2, 1e-6);
  EXPECT_NEAR(find(s, "ground").inlier_ratio, 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(find(s, "moving_car").median_error, 2.0, 1e-6);
  EXPECT_EQ(find(s, "moving_car").inlier_ratio, 0.0);
  EXPECT_NEAR(find(s, "static").median_error, 0.25, 1e-6);
  EXPECT_NEAR(find(s, "static").inlier_ratio, 0.75, 1e-12);
  EXPECT_EQ(find(s, "dynamic").count, 1);
  EXPECT_EQ(find(s, "all").count, 5);
  EXPECT_NEAR(find(s, "all").median_error, 0.3, 1e-6);
}

}  // namespace

TEST(PerClass, CellsGetTheMajorityLabel) {
  const TinyScan scan;
  const CellClassifier cells(scan.cloud, scan.labels, 0.25f, 8);
  EXPECT_EQ(cells.cells(), 3u);
  const CellLabel* a = cells.classify({1.0, 1.0, 0.6});
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(a->cls, PointClass::kGround);
  EXPECT_FALSE(a->dynamic);
  EXPECT_EQ(a->points, 4);
  const CellLabel* b = cells.classify({5.0, 1.0, 1.0});
  ASSERT_NE(b, nullptr);
  EXPECT_EQ(b->cls, PointClass::kMovingCar);
  EXPECT_TRUE(b->dynamic);
  const CellLabel* c = cells.classify({-0.1, -1.9, 0.1});
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->cls, PointClass::kVegetation);
  EXPECT_EQ(cells.classify({50, 50, 50}), nullptr);
  EXPECT_EQ(cells.classify({2.5, 1.0, 0.5}), nullptr);  // 0.5 m past the face: too far
  EXPECT_EQ(cells.classify({NAN, 0, 0}), nullptr);
}

TEST(PerClass, MismatchedLabelsAreRejected) {
  TinyScan scan;
  scan.labels.pop_back();
  EXPECT_THROW(CellClassifier(scan.cloud, scan.labels), std::invalid_argument);
}

TEST(PerClass, RegressionErrorUsesTheGtPose) {
  const TinyScan scan;
  const CellClassifier cells(scan.cloud, scan.labels);
  const auto cs = classify_records(records(), cells, gt_pose());
  ASSERT_EQ(cs.size(), 6u);
  EXPECT_NEAR(cs[0].error, 0.1, 1e-9);
  EXPECT_NEAR(cs[3].error, 2.0, 1e-9);
  EXPECT_TRUE(cs[2].matched);
  EXPECT_EQ(cs[2].cls, PointClass::kGround);
  EXPECT_FALSE(cs[5].matched);
  expect_tiny_stats(class_stats(cs));
}

TEST(PerClass, JoinsRecordsWithLabelsOnDisk) {
  const auto root = reloc::eval::testing::temp_dir("perclass");
  const TinyScan scan;
  // Two scans; records only for scan 1, whose GT pose is the rotated one.
  reloc::eval::testing::write_native_dataset(root, "s", {Pose::Identity(), gt_pose()}, scan.cloud, scan.labels);
  auto recs = records();
  for (auto& r : recs) r.index = 1;
  write_correspondences_csv(root + "/c.corr.csv", recs);
  const auto back = read_correspondences_csv(root + "/c.corr.csv");
  ASSERT_EQ(back.size(), recs.size());
  EXPECT_NEAR((back[1].pred - recs[1].pred).norm(), 0, 1e-5);
  EXPECT_EQ(back[1].inlier, false);
  const PerClassResult res = evaluate_per_class(back, load_dataset(root));
  EXPECT_EQ(res.records, 6u);
  EXPECT_EQ(res.scans, 1u);
  EXPECT_EQ(res.unmatched, 1u);
  expect_tiny_stats(res.stats);
  // A record for a scan that does not exist is a clear error.
  recs[0].index = 7;
  EXPECT_THROW(evaluate_per_class(recs, load_dataset(root)), std::runtime_error);
}

TEST(Correspondences, ReaderRejectsBadFiles) {
  const auto dir = reloc::eval::testing::temp_dir("corrbad");
  auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir + "/" + name) << text;
    return dir + "/" + name;
  };
  const std::string h = std::string(kCorrespondenceCsvHeader) + "\n";
  EXPECT_THROW(read_correspondences_csv(write("a", "")), IoError);
  EXPECT_THROW(read_correspondences_csv(write("b", "x,y\n")), IoError);
  EXPECT_THROW(read_correspondences_csv(write("c", h + "s,0,1,2,3,4,5,6\n")), IoError);
  EXPECT_THROW(read_correspondences_csv(write("d", h + "s,0,1,2,x,4,5,6,1\n")), IoError);
  EXPECT_THROW(read_correspondences_csv(write("e", h + "s,0,1,2,3,4,5,6,2\n")), IoError);
  EXPECT_THROW(read_correspondences_csv(write("f", h + "s,-1,1,2,3,4,5,6,1\n")), IoError);
  EXPECT_THROW(read_correspondences_csv(dir + "/missing"), IoError);
  try {
    read_correspondences_csv(write("g", h + "s,0,1,2,3,4,5,6,1\ns,0,1,2,3,4,nan,6,1\n"));
    FAIL();
  } catch (const IoError& e) {
    EXPECT_EQ(e.line(), 3);
  }
  EXPECT_EQ(read_correspondences_csv(write("ok", h + "s,3,1,2,3,4,5,6,1\r\n\n")).size(), 1u);
  CorrespondenceRecord bad;
  bad.sequence = "a,b";
  EXPECT_THROW(write_correspondences_csv(dir + "/w.csv", {bad}), std::invalid_argument);
}
