#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>

#include "eval_test_util.hpp"
#include "reloc/eval/metrics.hpp"

using namespace reloc;
using namespace reloc::eval;
using reloc::eval::testing::result;
using reloc::eval::testing::straight_sequence;

namespace {

Dataset two_sequences() {
  Dataset ds;
  ds.root = "memory";
  ds.sequences.push_back(straight_sequence("s1", 6));
  ds.sequences.push_back(straight_sequence("s2", 3));
  return ds;
}

}  // namespace

TEST(Percentile, LinearInterpolation) {
  EXPECT_DOUBLE_EQ(percentile({40, 10, 30, 20}, 50), 25);
  EXPECT_DOUBLE_EQ(percentile({10, 20, 30, 40}, 90), 37);
  EXPECT_NEAR(percentile({10, 20, 30, 40}, 99), 39.7, 1e-12);
  EXPECT_DOUBLE_EQ(percentile({10, 20, 30, 40}, 0), 10);
  EXPECT_DOUBLE_EQ(percentile({10, 20, 30, 40}, 100), 40);
  EXPECT_DOUBLE_EQ(percentile({7}, 99), 7);
  EXPECT_TRUE(std::isnan(percentile({}, 50)));
}

TEST(Metrics, KnownErrorsGiveExactMeansMediansRecalls) {
  const Dataset ds = two_sequences();
  // t errors {0, 0.3, 1.5} (m), r errors {0, 0.5, 3} (deg), plus one low-confidence and one
  // pose-less reply: 5 queries, 2 failures.
  std::vector<ResultRow> rows = {result("s1", 0, 0.0, 0.0, "ok", 10), result("s1", 1, 0.3, 0.5, "ok", 20),
                                 result("s1", 2, 1.5, 3.0, "ok", 30), result("s1", 3, 0.0, 0.0, "low_confidence", 40),
                                 result("s1", 4, 0.0, 0.0, "ok", 50)};
  rows[4].t.setConstant(std::numeric_limits<double>::quiet_NaN());
  const MethodEval me = evaluate_method("m", rows, ds);
  ASSERT_EQ(me.sequences.size(), 1u);
  const SequenceMetrics& s = me.sequences[0];
  EXPECT_EQ(s.sequence, "s1");
  EXPECT_EQ(s.queries, 5);
  EXPECT_EQ(s.failures, 2);
  EXPECT_NEAR(s.mean_t, 0.6, 1e-9);
  EXPECT_NEAR(s.median_t, 0.3, 1e-9);
  EXPECT_NEAR(s.mean_r, 3.5 / 3.0, 1e-6);
  EXPECT_NEAR(s.median_r, 0.5, 1e-6);
  EXPECT_DOUBLE_EQ(s.recall[0], 2.0 / 5.0);  // (0.5 m, 1 deg): queries 0, 1
  EXPECT_DOUBLE_EQ(s.recall[1], 2.0 / 5.0);  // (1 m, 2 deg): 1.5 m misses
  EXPECT_DOUBLE_EQ(s.recall[2], 3.0 / 5.0);  // (2 m, 5 deg): failures still miss
  EXPECT_DOUBLE_EQ(s.latency_p50, 30);
  EXPECT_DOUBLE_EQ(s.latency_p90, 46);
  // The per-query records keep the failure reason and the errors.
  ASSERT_EQ(me.queries[0].size(), 5u);
  EXPECT_TRUE(me.queries[0][3].failed);
  EXPECT_TRUE(std::isnan(me.queries[0][3].t_err));
  EXPECT_TRUE(me.queries[0][4].failed);
  EXPECT_FALSE(me.queries[0][1].failed);
  EXPECT_NEAR(me.queries[0][1].t_err, 0.3, 1e-9);
}

TEST(Metrics, LowConfidencePosesAreScoredOnlyWhenAsked) {
  const Dataset ds = two_sequences();
  const std::vector<ResultRow> rows = {result("s1", 0, 0.2, 0.4, "ok"), result("s1", 1, 4.0, 6.0, "low_confidence"),
                                       result("s1", 2, 1.0, 1.0, "timeout")};
  const SequenceMetrics strict = evaluate_method("m", rows, ds).sequences[0];
  EXPECT_EQ(strict.failures, 2);
  EXPECT_NEAR(strict.mean_t, 0.2, 1e-9);
  const MethodEval lenient = evaluate_method("m", rows, ds, "r.csv", true);
  EXPECT_EQ(lenient.sequences[0].failures, 1);  // the timeout has no pose worth scoring
  EXPECT_NEAR(lenient.sequences[0].mean_t, 2.1, 1e-9);
  EXPECT_NEAR(lenient.queries[0][1].t_err, 4.0, 1e-9);
  EXPECT_DOUBLE_EQ(lenient.sequences[0].recall[2], 1.0 / 3.0);
}

TEST(Metrics, AverageIsMeanOfSequencesAndCountsAreSums) {
  const Dataset ds = two_sequences();
  const std::vector<ResultRow> rows = {result("s2", 0, 0.9, 1.9), result("s1", 0, 0.2, 0.4), result("s1", 1, 0.4, 0.8),
                                       result("s2", 1, 3.0, 4.0, "timeout")};
  const MethodEval me = evaluate_method("m", rows, ds);
  ASSERT_EQ(me.sequences.size(), 2u);
  EXPECT_EQ(me.sequences[0].sequence, "s1");  // dataset order, not input order
  EXPECT_EQ(me.sequences[1].sequence, "s2");
  EXPECT_NEAR(me.sequences[0].mean_t, 0.3, 1e-9);
  EXPECT_NEAR(me.sequences[1].mean_t, 0.9, 1e-9);
  EXPECT_NEAR(me.average.mean_t, 0.6, 1e-9);
  EXPECT_NEAR(me.average.mean_r, (0.6 + 1.9) / 2, 1e-6);
  EXPECT_EQ(me.average.queries, 4);
  EXPECT_EQ(me.average.failures, 1);
  // s1 recall(0.5,1) = 1, s2 = 0 (one at 0.9 m / 1.9 deg, one failure) -> average 0.5.
  EXPECT_DOUBLE_EQ(me.average.recall[0], 0.5);
  EXPECT_DOUBLE_EQ(me.sequences[1].recall[1], 0.5);
}

TEST(Metrics, AllFailedSequenceHasNoErrorsButCountsFailures) {
  const Dataset ds = two_sequences();
  const MethodEval me = evaluate_method("m", {result("s2", 0, 0, 0, "bad_input")}, ds);
  ASSERT_EQ(me.sequences.size(), 1u);
  EXPECT_EQ(me.sequences[0].failures, 1);
  EXPECT_TRUE(std::isnan(me.sequences[0].mean_t));
  EXPECT_DOUBLE_EQ(me.sequences[0].recall[2], 0.0);
}

TEST(Metrics, BadRowsGiveClearErrors) {
  const Dataset ds = two_sequences();
  try {
    match_to_ground_truth({result("nope", 0, 0, 0)}, ds, "r.csv");
    FAIL() << "unknown sequence accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("r.csv"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("nope"), std::string::npos);
  }
  EXPECT_THROW(match_to_ground_truth({result("s2", 3, 0, 0)}, ds), std::runtime_error);
  EXPECT_THROW(match_to_ground_truth({result("s2", -1, 0, 0)}, ds), std::runtime_error);
  EXPECT_THROW(match_to_ground_truth({result("s1", 1, 0, 0), result("s1", 1, 0, 0)}, ds), std::runtime_error);
}

TEST(Metrics, DegenerateQuaternionIsAFailureNotACrash) {
  const Dataset ds = two_sequences();
  auto r = result("s1", 0, 0, 0);
  r.q = Eigen::Quaterniond(0, 0, 0, 0);
  const auto qs = match_to_ground_truth({r}, ds);
  EXPECT_TRUE(qs[0].failed);
}
