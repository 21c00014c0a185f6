#pragma once
// Tables and CSV of the metrics, laid out like the paper's Tables 1-2 (methods as rows, sequences
// as columns, an average column last) and Table 4 (per-class regression error / inlier ratio).
#include <string>
#include <vector>

#include "reloc/eval/metrics.hpp"
#include "reloc/eval/per_class.hpp"

namespace reloc::eval {

// Union of the methods' sequences in first-seen order (methods share the dataset order).
std::vector<std::string> sequence_columns(const std::vector<MethodEval>& methods);

// Cells "mean_t m / mean_r °"; the best translation and rotation of each column in bold.
std::string markdown_mean_table(const std::vector<MethodEval>& methods);
// Cells "median_t m / median_r ° · R1/R2/R3 %" with the recalls at kRecallThresholds.
std::string markdown_median_recall_table(const std::vector<MethodEval>& methods);
// Queries, failures and latency percentiles per method (pooled over sequences).
std::string markdown_failure_latency_table(const std::vector<MethodEval>& methods);
// Classes as rows, methods as columns, cells "median error m / inlier ratio %" (paper Table 4).
std::string markdown_per_class_table(const std::vector<std::string>& methods,
                                     const std::vector<std::vector<ClassStats>>& stats);
// The whole table.md: the tables above with a short legend.
std::string markdown_report(const std::vector<MethodEval>& methods, const std::vector<std::string>& class_methods,
                            const std::vector<std::vector<ClassStats>>& class_stats);

// One row per (method, sequence) plus each method's "average" row; every number of SequenceMetrics.
void write_metrics_csv(const std::string& path, const std::vector<MethodEval>& methods);
// One row per (method, class).
void write_per_class_csv(const std::string& path, const std::vector<std::string>& methods,
                         const std::vector<std::vector<ClassStats>>& stats);
// One row per (method, query): status, errors, GT and estimated position, latency; what the
// trajectory and error-CDF pictures are drawn from (tools/plot/reloc_plot.py).
void write_queries_csv(const std::string& path, const std::vector<MethodEval>& methods);
// The GT position of every scan of the given sequences (the whole trajectory, answered or not).
void write_ground_truth_csv(const std::string& path, const Dataset& dataset, const std::vector<std::string>& sequences);

}  // namespace reloc::eval
