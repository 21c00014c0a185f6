#pragma once
// Calibration of the server's confidence gate (issue #11): the server answers `ok` when a pose has
// inliers >= min_inliers and inlier_ratio >= min_inlier_ratio, else `low_confidence`. Given one
// method's results CSV against a dataset's ground truth, calibrate_gate picks the thresholds that
// pass the most queries (coverage) while the passed poses are within the success criterion at
// least `target` of the time (precision), by an exhaustive search over the observed values.
// leave_one_sequence_out is the honest estimate: each sequence gated by thresholds fitted on the
// others. `reloc_eval calibrate-gate` (tools/eval/README.md) writes the JSON of gate_report_json.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "reloc/io/dataset.hpp"
#include "reloc/io/results_csv.hpp"

namespace reloc::eval {

// A pose is correct when within both (the (2 m, 5°) recall bucket of the tables).
struct GateCriterion {
  double t_m = 2.0, r_deg = 5.0;
};

// One query of the calibration set.
struct GateSample {
  std::string sequence;
  int index = 0;
  bool has_pose = false;  // a pose the gate could pass: status ok or low_confidence, pose finite
  int inliers = 0;
  double inlier_ratio = 0;  // a non-finite ratio passes every ratio threshold (as in the server)
  bool correct = false;  // has_pose and within the criterion
};

struct GateThresholds {
  int min_inliers = 0;
  double min_inlier_ratio = 0;
};

// The server's rule (server/src/gate.cpp): passed unless inliers < min_inliers or ratio < min_ratio.
bool gate_passes(const GateThresholds& gate, const GateSample& s);

struct GateCounts {
  int queries = 0;  // every query (rows of the results CSV)
  int with_pose = 0;  // queries with a pose (the gate can only pass these)
  int passed = 0;  // passed by the gate (would be answered `ok`)
  int correct = 0;  // passed and within the criterion
  double precision() const;  // correct / passed; NaN when nothing passed
  double coverage() const;  // passed / queries; NaN without queries
  GateCounts& operator+=(const GateCounts& o);
};
GateCounts apply_gate(const GateThresholds& gate, const std::vector<GateSample>& samples);

struct GateFit {
  double target = 0.99;
  std::vector<std::string> sequences;  // calibrated on (first-appearance order)
  // Reachable: some gate passing >= 1 query has precision >= target; `gate` is the one of most
  // coverage (ties: most correct, then the larger min_inliers, then the larger min_inlier_ratio).
  bool reachable = false;
  GateThresholds gate;
  GateCounts counts;  // of `gate` on the calibration samples (zero passed when unreachable)
  // The most precise gate passing >= 1 query (ties: most passed, then larger thresholds), reported
  // whether or not the target is reachable; `has_best` false when no query has a pose.
  bool has_best = false;
  GateThresholds best_gate;
  GateCounts best_counts;
};

// Candidates: every (observed min_inliers, observed finite ratio) pair of the samples with a pose,
// plus ratio 0; O(distinct inlier counts x samples). target in (0, 1]; throws std::invalid_argument.
GateFit calibrate_gate(const std::vector<GateSample>& samples, double target);

struct HeldOutFold {
  std::string sequence;  // gated by `fit`, calibrated on every other sequence
  GateFit fit;
  GateCounts held_out;  // fit.gate on this sequence; nothing passes when fit is unreachable
};
struct LeaveOneOut {
  std::vector<HeldOutFold> folds;  // first-appearance order
  GateCounts pooled;  // sums over the folds
};
// Throws std::invalid_argument with fewer than 2 sequences.
LeaveOneOut leave_one_sequence_out(const std::vector<GateSample>& samples, double target);

// One sample per row (row order), matched to the ground truth like the tables (errors: unknown
// sequence, index out of range, repeated query). A low_confidence row's pose counts: the gate being
// calibrated may pass what the gate of the run that wrote the CSV did not.
std::vector<GateSample> gate_samples(const std::vector<ResultRow>& rows, const Dataset& dataset,
                                     const GateCriterion& criterion, const std::string& source = "results");

struct GateReportInput {
  std::string dataset, results;  // paths, as given
  GateCriterion criterion;
  GateFit fit;  // on every sequence
  const LeaveOneOut* loo = nullptr;  // optional
  std::string date;  // ISO 8601 UTC
};
nlohmann::json gate_report_json(const GateReportInput& in);
// A short markdown section (bench results): the held-out gate per sequence and pooled, and the gate
// fitted on every sequence.
std::string gate_report_markdown(const GateReportInput& in, const std::string& title);

}  // namespace reloc::eval
