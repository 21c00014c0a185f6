// Confidence-gate calibration (reloc/eval/gate.hpp) and `reloc_eval calibrate-gate`.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "eval_test_util.hpp"
#include "reloc/eval/gate.hpp"

namespace fs = std::filesystem;
using namespace reloc;
using namespace reloc::eval;

namespace {

GateSample sample(const std::string& seq, int inliers, double ratio, bool correct, bool has_pose = true) {
  static int index = 0;
  GateSample s;
  s.sequence = seq;
  s.index = index++;
  s.has_pose = has_pose;
  s.inliers = inliers;
  s.inlier_ratio = ratio;
  s.correct = has_pose && correct;
  return s;
}

void add(std::vector<GateSample>& v, int n, const GateSample& s) {
  for (int i = 0; i < n; ++i) v.push_back(s);
}

// 100 correct poses (inliers 50..149, ratio 0.5); wrong ones at inliers 10..14 (ratio 0.5) and at
// ratio 0.05 (inliers 200); 2 queries without a pose: 110 queries.
std::vector<GateSample> known_set() {
  std::vector<GateSample> v;
  for (int i = 0; i < 100; ++i) v.push_back(sample("a", 50 + i, 0.5, true));
  for (int i = 10; i <= 14; ++i) v.push_back(sample("a", i, 0.5, false));
  add(v, 3, sample("a", 200, 0.05, false));
  add(v, 2, sample("a", 0, 0, false, false));
  return v;
}

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

}  // namespace

TEST(GateSearch, ReachableTargetGivesTheMostCoverage) {
  const auto v = known_set();
  // At 0.99 one wrong pose in 101 is allowed: the one at 14 inliers (the ratio-0.05 ones come three
  // at a time, 100 / 103 < 0.99).
  GateFit f = calibrate_gate(v, 0.99);
  ASSERT_TRUE(f.reachable);
  EXPECT_EQ(f.gate.min_inliers, 14);
  EXPECT_DOUBLE_EQ(f.gate.min_inlier_ratio, 0.5);
  EXPECT_EQ(f.counts.queries, 110);
  EXPECT_EQ(f.counts.with_pose, 108);
  EXPECT_EQ(f.counts.passed, 101);
  EXPECT_EQ(f.counts.correct, 100);
  EXPECT_NEAR(f.counts.precision(), 100.0 / 101.0, 1e-12);
  EXPECT_NEAR(f.counts.coverage(), 101.0 / 110.0, 1e-12);
  EXPECT_EQ(f.sequences, std::vector<std::string>{"a"});
  // The chosen gate applied again gives the same counts (the server's rule).
  const GateCounts again = apply_gate(f.gate, v);
  EXPECT_EQ(again.passed, 101);
  EXPECT_EQ(again.correct, 100);
  // A perfect gate must drop every wrong pose: the smallest correct inlier count, ratio 0.5.
  f = calibrate_gate(v, 1.0);
  ASSERT_TRUE(f.reachable);
  EXPECT_EQ(f.gate.min_inliers, 50);
  EXPECT_DOUBLE_EQ(f.gate.min_inlier_ratio, 0.5);
  EXPECT_EQ(f.counts.passed, 100);
  EXPECT_EQ(f.counts.correct, 100);
  // A loose target passes every pose: the smallest observed values.
  f = calibrate_gate(v, 0.9);
  ASSERT_TRUE(f.reachable);
  EXPECT_EQ(f.counts.passed, 108);
  EXPECT_EQ(f.gate.min_inliers, 10);
  EXPECT_DOUBLE_EQ(f.gate.min_inlier_ratio, 0.05);
  EXPECT_THROW(calibrate_gate(v, 0.0), std::invalid_argument);
  EXPECT_THROW(calibrate_gate(v, 1.5), std::invalid_argument);
}

TEST(GateSearch, UnreachableTargetReportsTheBestPrecision) {
  // The strongest pose is wrong: every gate passes a prefix of 1 wrong, 2 right, 3 wrong, 4 right.
  std::vector<GateSample> v = {sample("a", 100, 0.9, false), sample("a", 90, 0.8, true), sample("a", 80, 0.7, false),
                               sample("a", 70, 0.6, true), sample("a", 0, 0, false, false)};
  const GateFit f = calibrate_gate(v, 0.99);
  EXPECT_FALSE(f.reachable);
  EXPECT_EQ(f.counts.passed, 0);
  EXPECT_EQ(f.counts.queries, 5);
  ASSERT_TRUE(f.has_best);
  EXPECT_DOUBLE_EQ(f.best_counts.precision(), 0.5);
  EXPECT_EQ(f.best_counts.passed, 4);  // 1/2 and 2/4 tie: the one passing more
  EXPECT_EQ(f.best_gate.min_inliers, 70);
  EXPECT_DOUBLE_EQ(f.best_gate.min_inlier_ratio, 0.6);
  GateReportInput in;
  in.fit = f;
  const auto j = gate_report_json(in);
  EXPECT_FALSE(j["reachable"].get<bool>());
  EXPECT_TRUE(j["gate"].is_null());
  EXPECT_TRUE(j["precision"].is_null());
  EXPECT_DOUBLE_EQ(j["best_precision"]["precision"].get<double>(), 0.5);
  EXPECT_NE(j["message"].get<std::string>().find("no gate reaches precision 0.99"), std::string::npos) << j["message"];
  EXPECT_NE(gate_report_markdown(in, "T").find("no gate reaches the target"), std::string::npos);
  // At 0.5 it is reachable, with every pose passed.
  const GateFit half = calibrate_gate(v, 0.5);
  ASSERT_TRUE(half.reachable);
  EXPECT_EQ(half.counts.passed, 4);
  // No pose at all: nothing to calibrate, no best either.
  const GateFit none = calibrate_gate({sample("a", 0, 0, false, false)}, 0.99);
  EXPECT_FALSE(none.reachable);
  EXPECT_FALSE(none.has_best);
  in.fit = none;
  EXPECT_EQ(gate_report_json(in)["message"], "no gate: no query has a pose");
}

TEST(GateSearch, LeaveOneSequenceOutGatesEachSequenceByTheOthers) {
  std::vector<GateSample> v;
  add(v, 10, sample("a", 40, 0.5, true));
  v.push_back(sample("a", 28, 0.5, true));
  v.push_back(sample("a", 20, 0.5, false));
  add(v, 10, sample("b", 40, 0.5, true));
  v.push_back(sample("b", 30, 0.5, false));
  add(v, 10, sample("c", 40, 0.5, true));
  v.push_back(sample("c", 25, 0.5, false));
  v.push_back(sample("c", 0, 0, false, false));
  const LeaveOneOut loo = leave_one_sequence_out(v, 1.0);
  ASSERT_EQ(loo.folds.size(), 3u);
  // a: fitted on b, c (wrong at 30 and 25) -> 40; drops a's correct 28 too.
  EXPECT_EQ(loo.folds[0].sequence, "a");
  EXPECT_EQ(loo.folds[0].fit.sequences, (std::vector<std::string>{"b", "c"}));
  EXPECT_EQ(loo.folds[0].fit.gate.min_inliers, 40);
  EXPECT_EQ(loo.folds[0].held_out.passed, 10);
  EXPECT_EQ(loo.folds[0].held_out.correct, 10);
  EXPECT_EQ(loo.folds[0].held_out.queries, 12);
  // b: fitted on a, c (wrong at 20 and 25, right at 28) -> 28, which passes b's wrong 30.
  EXPECT_EQ(loo.folds[1].fit.gate.min_inliers, 28);
  EXPECT_EQ(loo.folds[1].held_out.passed, 11);
  EXPECT_EQ(loo.folds[1].held_out.correct, 10);
  EXPECT_NEAR(loo.folds[1].held_out.precision(), 10.0 / 11.0, 1e-12);
  // c: fitted on a, b (28 would pass b's wrong 30) -> 40.
  EXPECT_EQ(loo.folds[2].fit.gate.min_inliers, 40);
  EXPECT_EQ(loo.folds[2].held_out.passed, 10);
  EXPECT_EQ(loo.folds[2].held_out.queries, 12);
  EXPECT_EQ(loo.folds[2].held_out.with_pose, 11);
  EXPECT_EQ(loo.pooled.queries, 35);
  EXPECT_EQ(loo.pooled.passed, 31);
  EXPECT_EQ(loo.pooled.correct, 30);
  EXPECT_NEAR(loo.pooled.precision(), 30.0 / 31.0, 1e-12);
  EXPECT_NEAR(loo.pooled.coverage(), 31.0 / 35.0, 1e-12);

  // A fold whose other sequences reach no gate answers nothing ok.
  std::vector<GateSample> w;
  add(w, 3, sample("x", 50, 0.5, false));
  add(w, 3, sample("y", 60, 0.6, true));
  const LeaveOneOut l2 = leave_one_sequence_out(w, 0.99);
  ASSERT_EQ(l2.folds.size(), 2u);
  EXPECT_TRUE(l2.folds[0].fit.reachable);  // x gated by y's gate (60, 0.6): nothing of x passes
  EXPECT_EQ(l2.folds[0].held_out.passed, 0);
  EXPECT_FALSE(l2.folds[1].fit.reachable);  // y gated by x's: none reaches the target
  EXPECT_EQ(l2.folds[1].held_out.passed, 0);
  EXPECT_EQ(l2.folds[1].held_out.queries, 3);
  EXPECT_EQ(l2.pooled.passed, 0);
  EXPECT_TRUE(std::isnan(l2.pooled.precision()));
  GateReportInput in;
  in.fit = calibrate_gate(w, 0.99);
  in.loo = &l2;
  const auto j = gate_report_json(in);
  EXPECT_TRUE(j["leave_one_sequence_out"]["folds"][1]["gate"].is_null());
  EXPECT_DOUBLE_EQ(j["leave_one_sequence_out"]["pooled"]["coverage"].get<double>(), 0.0);
  EXPECT_NE(gate_report_markdown(in, "Confidence gate").find("| y | none reaches the target |"), std::string::npos)
      << gate_report_markdown(in, "Confidence gate");
  EXPECT_THROW(leave_one_sequence_out(known_set(), 0.99), std::invalid_argument);  // one sequence
}

TEST(GateSamples, MatchRowsToTheGroundTruthWithTheCriterion) {
  Dataset ds;
  ds.sequences.push_back(reloc::eval::testing::straight_sequence("s", 10));
  using reloc::eval::testing::result;
  std::vector<ResultRow> rows = {result("s", 0, 0.5, 1.0),  // right
                                 result("s", 1, 2.0, 0.0),  // right: <= 2 m
                                 result("s", 2, 2.5, 0.0),  // wrong: 2.5 m
                                 result("s", 3, 0.0, 6.0),  // wrong: 6 deg
                                 result("s", 4, 0.1, 0.0, "low_confidence"),  // a pose: counted
                                 result("s", 5, 0.1, 0.0, "failed"),  // no pose
                                 result("s", 6, 0.1, 0.0, "bad_input")};
  rows[5].t.setConstant(std::numeric_limits<double>::quiet_NaN());
  for (std::size_t i = 0; i < rows.size(); ++i) rows[i].inliers = int(10 * i), rows[i].inlier_ratio = 0.1 * double(i);
  const auto s = gate_samples(rows, ds, GateCriterion{});
  ASSERT_EQ(s.size(), rows.size());
  const bool want_pose[] = {true, true, true, true, true, false, false};
  const bool want_correct[] = {true, true, false, false, true, false, false};
  for (std::size_t i = 0; i < s.size(); ++i) {
    EXPECT_EQ(s[i].has_pose, want_pose[i]) << i;
    EXPECT_EQ(s[i].correct, want_correct[i]) << i;
    EXPECT_EQ(s[i].inliers, int(10 * i));
  }
  EXPECT_TRUE(gate_samples(rows, ds, GateCriterion{3.0, 5.0})[2].correct);  // 2.5 m within 3 m
  rows.push_back(result("t", 0, 0, 0));
  EXPECT_THROW(gate_samples(rows, ds, GateCriterion{}), std::runtime_error);  // unknown sequence
}

TEST(GateCommand, WritesTheGateJsonAndFailsCleanly) {
  const char* build = std::getenv("RELOC_BUILD_DIR");
  if (!build) GTEST_SKIP() << "RELOC_BUILD_DIR not set (run through ctest)";
  const std::string exe = std::string(build) + "/tools/eval/reloc_eval";
  ASSERT_TRUE(fs::exists(exe)) << exe;
  const auto root = reloc::eval::testing::temp_dir("gate_cli");
  // Two test sequences of 20 scans along x.
  nlohmann::json seqs = nlohmann::json::array();
  std::vector<ResultRow> rows;
  for (const std::string name : {"s1", "s2"}) {
    const Sequence q = reloc::eval::testing::straight_sequence(name, 20);
    fs::create_directories(root + "/data/" + name + "/velodyne");
    for (const auto& p : q.scan_paths) std::ofstream(root + "/data/" + p, std::ios::binary);
    write_kitti_poses(root + "/data/" + name + "/poses.txt", q.T_world_lidar);
    write_times(root + "/data/" + name + "/times.txt", q.times);
    seqs.push_back({{"name", name}, {"role", "test"}});
    for (int i = 0; i < 20; ++i) {  // right at >= 30 inliers, wrong (5 m) below
      ResultRow r = reloc::eval::testing::result(name, i, i < 4 ? 5.0 : 0.2, 0.5);
      r.inliers = 20 + 5 * i;
      r.inlier_ratio = 0.3;
      rows.push_back(r);
    }
  }
  write_manifest(root + "/data", {{"name", "gate"}, {"sequences", seqs}});
  write_results_csv(root + "/full.csv", rows);
  const std::string base = exe + " calibrate-gate --dataset " + root + "/data --results " + root + "/full.csv";
  const std::string ok = base + " --leave-one-out --out " + root + "/gate.json --markdown " + root +
                         "/gate.md --title 'Confidence gate (test)' 2> " + root + "/err.txt";
  ASSERT_EQ(std::system(ok.c_str()), 0) << slurp(root + "/err.txt");
  const auto j = nlohmann::json::parse(slurp(root + "/gate.json"));
  EXPECT_TRUE(j["reachable"].get<bool>());
  EXPECT_EQ(j["gate"]["min_inliers"], 40);
  EXPECT_DOUBLE_EQ(j["gate"]["min_inlier_ratio"].get<double>(), 0.3);
  EXPECT_DOUBLE_EQ(j["coverage"].get<double>(), 32.0 / 40.0);
  EXPECT_DOUBLE_EQ(j["precision"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(j["target_precision"].get<double>(), 0.99);
  EXPECT_EQ(j["sequences"], (nlohmann::json{"s1", "s2"}));
  EXPECT_EQ(j["counts"]["passed"], 32);
  EXPECT_EQ(j["leave_one_sequence_out"]["folds"].size(), 2u);
  EXPECT_EQ(j["leave_one_sequence_out"]["pooled"]["counts"]["passed"], 32);
  EXPECT_FALSE(j["date"].get<std::string>().empty());
  const std::string md = slurp(root + "/gate.md");
  EXPECT_NE(md.find("### Confidence gate (test)"), std::string::npos) << md;
  EXPECT_NE(md.find("| pooled | | 100.0 % | 80.0 % | 32 / 40 |"), std::string::npos) << md;
  // Every pose wrong: no gate, exit 3, the JSON says so.
  for (auto& r : rows) r.t.x() += 10;
  write_results_csv(root + "/bad.csv", rows);
  const std::string unreachable = exe + " calibrate-gate --dataset " + root + "/data --results " + root +
                                  "/bad.csv --out " + root + "/none.json 2> " + root + "/err3.txt";
  EXPECT_EQ(WEXITSTATUS(std::system(unreachable.c_str())), 3);
  const auto n = nlohmann::json::parse(slurp(root + "/none.json"));
  EXPECT_FALSE(n["reachable"].get<bool>());
  EXPECT_TRUE(n["gate"].is_null());
  EXPECT_NE(slurp(root + "/err3.txt").find("no gate reaches precision"), std::string::npos);
  // Bad inputs: exit 1 naming the problem.
  const std::string missing = base + "x --out " + root + "/x.json 2> " + root + "/err1.txt";
  EXPECT_EQ(WEXITSTATUS(std::system(missing.c_str())), 1);
  EXPECT_NE(slurp(root + "/err1.txt").find("full.csvx"), std::string::npos);
  const std::string target = base + " --target 1.5 2> /dev/null";
  EXPECT_NE(std::system(target.c_str()), 0);
  // The tables command still needs its options.
  EXPECT_NE(std::system((exe + " --dataset " + root + "/data 2> /dev/null").c_str()), 0);
}
