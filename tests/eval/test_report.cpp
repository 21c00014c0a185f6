#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <sstream>

#include "eval_test_util.hpp"
#include "reloc/eval/report.hpp"

using namespace reloc;
using namespace reloc::eval;
using reloc::eval::testing::result;

namespace {

std::vector<std::string> lines(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

int count(const std::string& s, char c) { return int(std::count(s.begin(), s.end(), c)); }

std::vector<MethodEval> two_methods() {
  Dataset ds;
  ds.sequences.push_back(reloc::eval::testing::straight_sequence("seq-a", 4));
  ds.sequences.push_back(reloc::eval::testing::straight_sequence("seq-b", 4));
  // "good": 0.2 m / 0.5 deg everywhere; "bad": 1.0 m / 2.5 deg on seq-a, seq-b missing.
  std::vector<ResultRow> good, bad;
  for (int i = 0; i < 4; ++i) {
    good.push_back(result("seq-a", i, 0.2, 0.5));
    good.push_back(result("seq-b", i, 0.2, 0.5));
    bad.push_back(result("seq-a", i, 1.0, 2.5, i == 3 ? "low_confidence" : "ok"));
  }
  return {evaluate_method("good", good, ds), evaluate_method("bad | method", bad, ds)};
}

}  // namespace

TEST(Report, MeanTableHasMethodRowsAndSequenceColumns) {
  const auto methods = two_methods();
  const auto l = lines(markdown_mean_table(methods));
  ASSERT_EQ(l.size(), 4u);  // header, separator, 2 methods
  EXPECT_EQ(l[0], "| Method | `seq-a` | `seq-b` | Avg. |");
  EXPECT_EQ(l[1], "|---|---|---|---|");
  EXPECT_EQ(l[2], "| good | **0.20** m / **0.50**° | **0.20** m / **0.50**° | **0.20** m / **0.50**° |");
  // The pipe in the method name is escaped; the missing sequence is a dash; the average only
  // covers what the method answered.
  EXPECT_EQ(l[3], "| bad \\| method | 1.00 m / 2.50° | — | 1.00 m / 2.50° |");
  for (const auto& row : l) EXPECT_EQ(count(row, '|') - count(row, '\\'), 5) << row;
}

TEST(Report, MedianRecallTableCells) {
  const auto l = lines(markdown_median_recall_table(two_methods()));
  ASSERT_EQ(l.size(), 4u);
  EXPECT_NE(l[2].find("| 0.20 m / 0.50° · 100/100/100 % |"), std::string::npos) << l[2];
  // bad: 3 ok at 1.0 m / 2.5 deg + 1 failure: recall (2 m, 5 deg) = 75 %.
  EXPECT_NE(l[3].find("| 1.00 m / 2.50° · 0/0/75 % |"), std::string::npos) << l[3];
}

TEST(Report, FailureLatencyTable) {
  const auto l = lines(markdown_failure_latency_table(two_methods()));
  ASSERT_EQ(l.size(), 4u);
  EXPECT_EQ(l[2], "| good | 8 | 0 | 10.0 | 10.0 | 10.0 |");
  EXPECT_EQ(l[3], "| bad \\| method | 4 | 1 | 10.0 | 10.0 | 10.0 |");
}

TEST(Report, PerClassTableRowsAndColumns) {
  std::vector<ClassStats> a = {
      {"ground", 4, 0.5, 0.75}, {"static", 4, 0.5, 0.75}, {"dynamic", 0, 0, 0}, {"all", 4, 0.5, 0.75}};
  std::vector<ClassStats> b = {
      {"moving_car", 2, 3.0, 0.5}, {"static", 0, 0, 0}, {"dynamic", 2, 3.0, 0.5}, {"all", 2, 3.0, 0.5}};
  const auto l = lines(markdown_per_class_table({"w/o LFE", "w/ LFE"}, {a, b}));
  ASSERT_EQ(l.size(), 7u);  // header, sep, ground, moving_car, static, dynamic, all
  EXPECT_EQ(l[0], "| Class | w/o LFE | w/ LFE |");
  EXPECT_EQ(l[2], "| ground | 0.50 m / 75.0 % (n=4) | — |");
  EXPECT_EQ(l[3], "| moving_car | — | 3.00 m / 50.0 % (n=2) |");
  EXPECT_EQ(l[4].substr(0, 10), "| static |");
  EXPECT_EQ(l[6], "| all | 0.50 m / 75.0 % (n=4) | 3.00 m / 50.0 % (n=2) |");
  EXPECT_THROW(markdown_per_class_table({"one"}, {a, b}), std::invalid_argument);
}

TEST(Report, MetricsCsvHasEveryRowAndColumn) {
  const auto dir = reloc::eval::testing::temp_dir("csv");
  const std::string path = dir + "/metrics.csv";
  write_metrics_csv(path, two_methods());
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  const auto l = lines(ss.str());
  ASSERT_EQ(l.size(), 1u + 3 + 2);  // header, good: 2 seqs + avg, bad: 1 seq + avg
  EXPECT_EQ(l[0].substr(0, 40), "method,sequence,queries,failures,mean_t_");
  for (const auto& row : l) EXPECT_EQ(count(row, ','), 13) << row;
  EXPECT_EQ(l[1].substr(0, 22), "good,seq-a,4,0,0.2,0.2");
  EXPECT_EQ(l[3].substr(0, 14), "good,average,8");
  EXPECT_EQ(l[4].substr(0, 22), "bad | method,seq-a,4,1");
}

TEST(Report, UnwritablePathThrows) {
  EXPECT_THROW(write_metrics_csv("/nonexistent-dir/x/metrics.csv", two_methods()), std::runtime_error);
}
