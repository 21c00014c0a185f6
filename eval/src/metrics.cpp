#include "reloc/eval/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <stdexcept>

namespace reloc::eval {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

const Sequence* find_sequence(const Dataset& ds, const std::string& name) {
  for (const auto& s : ds.sequences)
    if (s.name == name) return &s;
  return nullptr;
}

double mean_finite(const std::vector<double>& v) {
  double sum = 0;
  int n = 0;
  for (double x : v)
    if (std::isfinite(x)) sum += x, ++n;
  return n ? sum / n : kNaN;
}

}  // namespace

double percentile(std::vector<double> v, double p) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const double pos = std::clamp(p, 0.0, 100.0) / 100.0 * double(v.size() - 1);
  const std::size_t lo = std::size_t(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - double(lo)) * (v[hi] - v[lo]);
}

std::vector<QueryEval> match_to_ground_truth(const std::vector<ResultRow>& rows, const Dataset& dataset,
                                             const std::string& source, bool score_low_confidence) {
  std::vector<QueryEval> out;
  out.reserve(rows.size());
  std::set<std::pair<std::string, int>> seen;
  for (const auto& row : rows) {
    const Sequence* seq = find_sequence(dataset, row.sequence);
    if (!seq) throw std::runtime_error(source + ": sequence '" + row.sequence + "' is not in dataset " + dataset.root);
    if (row.index < 0 || std::size_t(row.index) >= seq->T_world_lidar.size())
      throw std::runtime_error(source + ": " + row.sequence + " index " + std::to_string(row.index) +
                               " out of range (sequence has " + std::to_string(seq->T_world_lidar.size()) + " poses)");
    if (!seen.insert({row.sequence, row.index}).second)
      throw std::runtime_error(source + ": " + row.sequence + " index " + std::to_string(row.index) + " appears twice");
    QueryEval q;
    q.sequence = row.sequence;
    q.index = row.index;
    q.status = row.status;
    q.latency_ms = row.latency_ms;
    const Pose& gt = seq->T_world_lidar[std::size_t(row.index)];
    q.gt_position = gt.translation();
    // A zero/degenerate quaternion is no pose either.
    const bool usable = row.has_pose() && row.q.norm() > 1e-6;
    const bool scored = row.status == "ok" || (score_low_confidence && row.status == "low_confidence");
    q.failed = !usable || !scored;
    if (usable)
      q.est_position = row.t;
    else
      q.est_position.setConstant(kNaN);
    if (q.failed) {
      q.t_err = q.r_err = kNaN;
    } else {
      const Pose est = make_pose(row.q.normalized(), row.t);
      q.t_err = translation_error(gt, est);
      q.r_err = rotation_error_deg(gt, est);
    }
    out.push_back(std::move(q));
  }
  return out;
}

SequenceMetrics compute_metrics(const std::string& sequence, const std::vector<QueryEval>& qs) {
  SequenceMetrics m;
  m.sequence = sequence;
  m.queries = int(qs.size());
  std::vector<double> te, re, lat;
  for (const auto& q : qs) {
    lat.push_back(q.latency_ms);
    if (q.failed) {
      ++m.failures;
      continue;
    }
    te.push_back(q.t_err);
    re.push_back(q.r_err);
  }
  if (te.empty()) {
    m.mean_t = m.median_t = m.mean_r = m.median_r = kNaN;
  } else {
    const ErrorSummary s = summarize_errors(te, re);
    m.mean_t = s.mean_t, m.median_t = s.median_t, m.mean_r = s.mean_r, m.median_r = s.median_r;
  }
  for (std::size_t k = 0; k < kRecallThresholds.size(); ++k)
    m.recall[k] =
        qs.empty() ? kNaN : recall_at(te, re, kRecallThresholds[k].t_m, kRecallThresholds[k].r_deg, m.queries);
  m.latency_p50 = percentile(lat, 50);
  m.latency_p90 = percentile(lat, 90);
  m.latency_p99 = percentile(lat, 99);
  return m;
}

SequenceMetrics average_metrics(const std::vector<SequenceMetrics>& per_sequence,
                                const std::vector<std::vector<QueryEval>>& queries) {
  SequenceMetrics a;
  a.sequence = "average";
  std::vector<double> mt, dt, mr, dr;
  std::array<std::vector<double>, 3> rec;
  for (const auto& s : per_sequence) {
    a.queries += s.queries;
    a.failures += s.failures;
    mt.push_back(s.mean_t), dt.push_back(s.median_t), mr.push_back(s.mean_r), dr.push_back(s.median_r);
    for (std::size_t k = 0; k < rec.size(); ++k) rec[k].push_back(s.recall[k]);
  }
  a.mean_t = mean_finite(mt), a.median_t = mean_finite(dt);
  a.mean_r = mean_finite(mr), a.median_r = mean_finite(dr);
  for (std::size_t k = 0; k < rec.size(); ++k) a.recall[k] = mean_finite(rec[k]);
  std::vector<double> lat;
  for (const auto& qs : queries)
    for (const auto& q : qs) lat.push_back(q.latency_ms);
  a.latency_p50 = percentile(lat, 50);
  a.latency_p90 = percentile(lat, 90);
  a.latency_p99 = percentile(lat, 99);
  return a;
}

MethodEval evaluate_method(const std::string& method, const std::vector<ResultRow>& rows, const Dataset& dataset,
                           const std::string& source, bool score_low_confidence) {
  MethodEval me;
  me.method = method;
  auto all = match_to_ground_truth(rows, dataset, source, score_low_confidence);
  std::map<std::string, std::vector<QueryEval>> by_seq;
  for (auto& q : all) by_seq[q.sequence].push_back(std::move(q));
  for (const auto& seq : dataset.sequences) {  // dataset order = the table's column order
    auto it = by_seq.find(seq.name);
    if (it == by_seq.end()) continue;
    auto& qs = it->second;
    std::sort(qs.begin(), qs.end(), [](const QueryEval& a, const QueryEval& b) { return a.index < b.index; });
    me.sequences.push_back(compute_metrics(seq.name, qs));
    me.queries.push_back(std::move(qs));
  }
  me.average = average_metrics(me.sequences, me.queries);
  return me;
}

}  // namespace reloc::eval
