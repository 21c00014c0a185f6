#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "eval_test_util.hpp"
#include "reloc/io/io_error.hpp"
#include "reloc/sim/point_class.hpp"
#include "reloc/eval/correspondences.hpp"
#include "reloc/eval/run.hpp"

namespace fs = std::filesystem;
using namespace reloc;
using namespace reloc::eval;

namespace {

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// Dataset "s" of 10 scans along x with a labelled 1-point-per-cell cloud, and two methods.
std::string make_inputs(const std::string& name) {
  const auto root = reloc::eval::testing::temp_dir(name);
  PointCloud cloud;
  std::vector<PointLabel> labels;
  for (int i = 0; i < 5; ++i) {
    cloud.push_back({1.0f + 2.0f * float(i), 1.0f, 0.5f});
    labels.push_back(
        {uint16_t(i < 3 ? PointClass::kBuilding : PointClass::kMovingCar), uint16_t(i < 3 ? 0 : kLabelDynamicFlag)});
  }
  std::vector<Pose, Eigen::aligned_allocator<Pose>> poses;
  for (int i = 0; i < 10; ++i)
    poses.push_back(make_pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(i, 0.1 * i, 0)));
  reloc::eval::testing::write_native_dataset(root + "/data", "s", poses, cloud, labels);
  fs::create_directories(root + "/results");
  std::vector<ResultRow> a, b;
  std::vector<CorrespondenceRecord> corr;
  for (int i = 0; i < 10; ++i) {
    ResultRow r = reloc::eval::testing::result("s", i, 0.1, 0.2);
    r.t.y() = 0.1 * i;
    a.push_back(r);
    r.t.x() += 2.0;
    r.status = i % 4 == 0 ? "low_confidence" : "ok";
    b.push_back(r);
    for (int k = 0; k < 5; ++k) {
      CorrespondenceRecord c;
      c.sequence = "s";
      c.index = i;
      c.cell = cloud.xyz[std::size_t(k)].cast<double>();
      c.pred = poses[std::size_t(i)] * c.cell + Eigen::Vector3d(k < 3 ? 0.5 : 3.0, 0, 0);
      c.inlier = k < 3;
      corr.push_back(c);
    }
  }
  write_results_csv(root + "/results/full.csv", a);
  write_results_csv(root + "/results/baseline.csv", b);
  write_correspondences_csv(root + "/results/full.corr.csv", corr);
  return root;
}

}  // namespace

TEST(Run, WritesTablesAndTheDataOfThePictures) {
  const auto root = make_inputs("run");
  EvalOptions opt;
  opt.dataset_root = root + "/data";
  opt.methods = methods_from_dir(root + "/results");
  ASSERT_EQ(opt.methods.size(), 2u);  // full.corr.csv is not a method
  EXPECT_EQ(opt.methods[0].name, "baseline");
  opt.out_dir = root + "/out";
  const EvalOutput out = run_eval(opt);
  for (const char* f : {"table.md", "metrics.csv", "per_class.csv", "queries.csv", "ground_truth.csv"})
    EXPECT_TRUE(fs::exists(root + "/out/" + f)) << f;
  EXPECT_EQ(out.files.size(), 5u);
  // Both methods' 10 queries, and the 10 GT positions of "s".
  auto line_count = [](const std::string& text) { return std::count(text.begin(), text.end(), '\n'); };
  EXPECT_EQ(line_count(slurp(root + "/out/queries.csv")), 1 + 2 * 10);
  EXPECT_EQ(line_count(slurp(root + "/out/ground_truth.csv")), 1 + 10);
  const std::string md = slurp(root + "/out/table.md");
  EXPECT_EQ(md, out.table_markdown);
  EXPECT_NE(md.find("| baseline | 2.10 m / **0.20**° | 2.10 m / **0.20**° |"), std::string::npos) << md;
  EXPECT_NE(md.find("| full | **0.10** m / **0.20**° |"), std::string::npos) << md;
  EXPECT_NE(md.find("| baseline | 10 | 3 |"), std::string::npos) << md;  // failures: 0, 4, 8
  EXPECT_NE(md.find("| building | 0.50 m / 100.0 % (n=30) |"), std::string::npos) << md;
  EXPECT_NE(md.find("| dynamic | 3.00 m / 0.0 % (n=20) |"), std::string::npos) << md;
  EXPECT_NE(md.find("| all | 0.50 m / 60.0 % (n=50) |"), std::string::npos) << md;
}

TEST(Run, BadInputsGiveClearErrors) {
  const auto root = make_inputs("runbad");
  EvalOptions opt;
  opt.dataset_root = root + "/data";
  opt.out_dir = root + "/out";
  EXPECT_THROW(run_eval(opt), std::invalid_argument);  // no methods
  opt.methods = {parse_method_arg("x=" + root + "/results/missing.csv")};
  EXPECT_THROW(run_eval(opt), IoError);
  opt.methods = {parse_method_arg("a=" + root + "/results/full.csv"),
                 parse_method_arg("a=" + root + "/results/baseline.csv")};
  EXPECT_THROW(run_eval(opt), std::invalid_argument);
  EXPECT_THROW(parse_method_arg("=x.csv"), std::invalid_argument);
  EXPECT_EQ(parse_method_arg("dir/my_run.csv").name, "my_run");
  EXPECT_EQ(parse_method_arg("ReLoc full=r.csv").name, "ReLoc full");
  EXPECT_THROW(methods_from_dir(root + "/nope"), std::runtime_error);
  opt.dataset_root = root + "/nope";
  opt.methods = {parse_method_arg(root + "/results/full.csv")};
  EXPECT_ANY_THROW(run_eval(opt));
}

TEST(Run, CommandLinePrintsTheTableAndFailsCleanly) {
  const char* build = std::getenv("RELOC_BUILD_DIR");
  if (!build) GTEST_SKIP() << "RELOC_BUILD_DIR not set (run through ctest)";
  const std::string exe = std::string(build) + "/tools/eval/reloc_eval";
  ASSERT_TRUE(fs::exists(exe)) << exe;
  const auto root = make_inputs("cli");
  const std::string cmd = exe + " --dataset " + root + "/data --method 'ReLoc full=" + root +
                          "/results/full.csv' --out " + root + "/out > " + root + "/stdout.txt 2> " + root +
                          "/stderr.txt";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << slurp(root + "/stderr.txt");
  EXPECT_NE(slurp(root + "/stdout.txt").find("| ReLoc full | 0.10 m / 0.20° |"), std::string::npos);
  EXPECT_TRUE(fs::exists(root + "/out/queries.csv"));
  EXPECT_FALSE(fs::exists(root + "/out/traj_reloc_full_s.png"));  // pictures: tools/plot/reloc-plot
  const std::string bad = exe + " --dataset " + root + "/data --method x=" + root + "/missing.csv --out " + root +
                          "/out2 2> " + root + "/err2.txt";
  EXPECT_NE(std::system(bad.c_str()), 0);
  EXPECT_NE(slurp(root + "/err2.txt").find("missing.csv"), std::string::npos);
}
