// The data files the evaluation pictures are drawn from (queries.csv, ground_truth.csv): their
// columns and values, row for row.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "eval_test_util.hpp"
#include "reloc/eval/report.hpp"

using namespace reloc;
using namespace reloc::eval;
using reloc::eval::testing::result;

namespace {

std::vector<std::vector<std::string>> read_rows(const std::string& path) {
  std::ifstream f(path);
  std::vector<std::vector<std::string>> rows;
  for (std::string line; std::getline(f, line);) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
    if (!line.empty() && line.back() == ',') cells.push_back("");
    rows.push_back(cells);
  }
  return rows;
}

double num(const std::string& s) { return std::stod(s); }

}  // namespace

TEST(PlotData, QueriesCsvHoldsEveryQueryWithErrorsAndPositions) {
  Dataset ds;
  ds.sequences.push_back(reloc::eval::testing::straight_sequence("s", 4));
  std::vector<ResultRow> rows;
  for (int i = 0; i < 4; ++i) rows.push_back(result("s", i, 0.5 * i, 2.0, i == 2 ? "timeout" : "ok", 10.0 + i));
  rows[3].t.setConstant(std::nan(""));  // answered "ok" without a pose
  const std::vector<MethodEval> methods = {evaluate_method("ReLoc full", rows, ds)};
  const auto dir = reloc::eval::testing::temp_dir("plotdata_q");
  write_queries_csv(dir + "/queries.csv", methods);
  const auto t = read_rows(dir + "/queries.csv");
  ASSERT_EQ(t.size(), 5u);
  const std::vector<std::string> header = {"method",  "sequence",  "index",   "status",    "failed",
                                           "t_err_m", "r_err_deg", "gt_x_m",  "gt_y_m",    "gt_z_m",
                                           "est_x_m", "est_y_m",   "est_z_m", "latency_ms"};
  EXPECT_EQ(t[0], header);
  for (std::size_t r = 1; r < t.size(); ++r) {
    ASSERT_EQ(t[r].size(), header.size()) << r;
    const int i = int(r) - 1;
    EXPECT_EQ(t[r][0], "ReLoc full");
    EXPECT_EQ(t[r][1], "s");
    EXPECT_EQ(t[r][2], std::to_string(i));
    EXPECT_DOUBLE_EQ(num(t[r][7]), i);  // GT at (i, 0, 0)
    EXPECT_DOUBLE_EQ(num(t[r][8]), 0.0);
    EXPECT_DOUBLE_EQ(num(t[r][13]), 10.0 + i);
    if (i == 2) {  // a failure: not scored, so no errors (the pose it sent back stays on record)
      EXPECT_EQ(t[r][3], "timeout");
      EXPECT_EQ(t[r][4], "1");
      EXPECT_EQ(t[r][5], "nan");
      EXPECT_EQ(t[r][6], "nan");
      EXPECT_NEAR(num(t[r][10]), 3.0, 1e-5);
    } else if (i == 3) {  // no pose: a failure without an estimate
      EXPECT_EQ(t[r][4], "1");
      EXPECT_EQ(t[r][5], "nan");
      for (int c = 10; c <= 12; ++c) EXPECT_EQ(t[r][std::size_t(c)], "nan") << c;
    } else {
      EXPECT_EQ(t[r][3], "ok");
      EXPECT_EQ(t[r][4], "0");
      EXPECT_NEAR(num(t[r][5]), 0.5 * i, 1e-5);
      EXPECT_NEAR(num(t[r][6]), 2.0, 1e-4);
      EXPECT_NEAR(num(t[r][10]), i + 0.5 * i, 1e-5);
    }
  }
}

TEST(PlotData, GroundTruthCsvHoldsTheWholeTrajectoryOfTheNamedSequences) {
  Dataset ds;
  ds.sequences.push_back(reloc::eval::testing::straight_sequence("a", 3));
  ds.sequences.push_back(reloc::eval::testing::straight_sequence("b", 5));
  ds.sequences.push_back(reloc::eval::testing::straight_sequence("unused", 2));
  const auto dir = reloc::eval::testing::temp_dir("plotdata_gt");
  write_ground_truth_csv(dir + "/gt.csv", ds, {"b", "a"});
  const auto t = read_rows(dir + "/gt.csv");
  ASSERT_EQ(t.size(), 1u + 5u + 3u);
  EXPECT_EQ(t[0], (std::vector<std::string>{"sequence", "index", "x_m", "y_m", "z_m"}));
  EXPECT_EQ(t[1], (std::vector<std::string>{"b", "0", "0", "0", "0"}));
  EXPECT_EQ(t[5], (std::vector<std::string>{"b", "4", "4", "0", "0"}));
  EXPECT_EQ(t[6], (std::vector<std::string>{"a", "0", "0", "0", "0"}));
  EXPECT_EQ(t[8], (std::vector<std::string>{"a", "2", "2", "0", "0"}));
  EXPECT_THROW(write_ground_truth_csv(dir + "/x.csv", ds, {"nope"}), std::out_of_range);
}
