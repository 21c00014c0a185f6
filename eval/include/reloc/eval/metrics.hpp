#pragma once
// Pose-error metrics of one method's results against a dataset's ground truth (paper Tables 1-2).
#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "reloc/io/dataset.hpp"
#include "reloc/core/geometry.hpp"
#include "reloc/io/results_csv.hpp"

namespace reloc::eval {

struct RecallThreshold {
  double t_m, r_deg;
};
inline constexpr std::array<RecallThreshold, 3> kRecallThresholds = {
    RecallThreshold{0.5, 1.0}, RecallThreshold{1.0, 2.0}, RecallThreshold{2.0, 5.0}};

// One query matched to its ground-truth pose.
struct QueryEval {
  std::string sequence;
  int index = 0;
  std::string status;
  bool failed = false;  // no pose, or a status not scored (only "ok" unless low_confidence is too)
  double t_err = 0, r_err = 0;  // NaN when failed
  Eigen::Vector3d gt_position = Eigen::Vector3d::Zero();
  Eigen::Vector3d est_position = Eigen::Vector3d::Zero();  // NaN when there is no pose
  double latency_ms = 0;
};

struct SequenceMetrics {
  std::string sequence;  // "average" for the average row
  int queries = 0, failures = 0;
  // Over the successful queries; NaN when there are none (printed as a dash, not as 0).
  double mean_t = 0, median_t = 0, mean_r = 0, median_r = 0;
  std::array<double, 3> recall{};  // per kRecallThresholds, over all queries (failures = misses)
  double latency_p50 = 0, latency_p90 = 0, latency_p99 = 0;  // ms, over all answered queries
};

struct MethodEval {
  std::string method;
  std::vector<SequenceMetrics> sequences;  // dataset order
  SequenceMetrics average;
  std::vector<std::vector<QueryEval>> queries;  // per entry of `sequences`, sorted by index
};

// Percentile with linear interpolation between order statistics (numpy's default); NaN for empty.
double percentile(std::vector<double> v, double p);

// Matches each row to the GT pose of (sequence, index). Throws std::runtime_error naming the
// source for an unknown sequence, an index out of range, or a (sequence, index) given twice.
// score_low_confidence: a pose the server returned as low_confidence is scored like an ok one
// (to see what the confidence thresholds reject); otherwise it counts as a failure.
std::vector<QueryEval> match_to_ground_truth(const std::vector<ResultRow>& rows, const Dataset& dataset,
                                             const std::string& source = "results", bool score_low_confidence = false);

SequenceMetrics compute_metrics(const std::string& sequence, const std::vector<QueryEval>& qs);
// Average row: means/medians/recalls are the mean of the per-sequence values (the paper's "Avg."
// column; sequences without a successful query are left out of the error means), counts are sums,
// latency percentiles are pooled over every query.
SequenceMetrics average_metrics(const std::vector<SequenceMetrics>& per_sequence,
                                const std::vector<std::vector<QueryEval>>& queries);

MethodEval evaluate_method(const std::string& method, const std::vector<ResultRow>& rows, const Dataset& dataset,
                           const std::string& source = "results", bool score_low_confidence = false);

}  // namespace reloc::eval
