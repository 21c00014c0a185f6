#include "reloc/eval/gate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <stdexcept>

#include "reloc/eval/metrics.hpp"

namespace reloc::eval {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// precision >= target without rounding surprises at exact targets (99 of 100 at 0.99).
bool meets(const GateCounts& c, double target) {
  return c.passed > 0 && double(c.correct) >= target * double(c.passed) - 1e-9;
}

// a more precise than b (exact: cross-multiplied counts); both passed > 0.
int compare_precision(const GateCounts& a, const GateCounts& b) {
  const long long l = static_cast<long long>(a.correct) * b.passed;
  const long long r = static_cast<long long>(b.correct) * a.passed;
  return l < r ? -1 : l > r ? 1 : 0;
}

bool larger_thresholds(const GateThresholds& a, const GateThresholds& b) {
  if (a.min_inliers != b.min_inliers) return a.min_inliers > b.min_inliers;
  return a.min_inlier_ratio > b.min_inlier_ratio;
}

std::vector<std::string> sequences_of(const std::vector<GateSample>& samples) {
  std::vector<std::string> out;
  for (const auto& s : samples)
    if (std::find(out.begin(), out.end(), s.sequence) == out.end()) out.push_back(s.sequence);
  return out;
}

nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json counts_json(const GateCounts& c) {
  return {{"queries", c.queries}, {"with_pose", c.with_pose}, {"passed", c.passed}, {"correct", c.correct}};
}

nlohmann::json thresholds_json(const GateThresholds& g) {
  return {{"min_inliers", g.min_inliers}, {"min_inlier_ratio", g.min_inlier_ratio}};
}

std::string pct(double v) {
  if (!std::isfinite(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.1f %%", 100.0 * v);
  return b;
}

std::string ratio_str(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

std::string gate_str(const GateThresholds& g) {
  return "min_inliers " + std::to_string(g.min_inliers) + ", min_inlier_ratio " + ratio_str(g.min_inlier_ratio);
}

}  // namespace

bool gate_passes(const GateThresholds& gate, const GateSample& s) {
  return s.has_pose && !(s.inliers < gate.min_inliers || s.inlier_ratio < gate.min_inlier_ratio);
}

double GateCounts::precision() const { return passed > 0 ? double(correct) / double(passed) : kNaN; }
double GateCounts::coverage() const { return queries > 0 ? double(passed) / double(queries) : kNaN; }
GateCounts& GateCounts::operator+=(const GateCounts& o) {
  queries += o.queries, with_pose += o.with_pose, passed += o.passed, correct += o.correct;
  return *this;
}

GateCounts apply_gate(const GateThresholds& gate, const std::vector<GateSample>& samples) {
  GateCounts c;
  for (const auto& s : samples) {
    ++c.queries;
    if (s.has_pose) ++c.with_pose;
    if (!gate_passes(gate, s)) continue;
    ++c.passed;
    if (s.correct) ++c.correct;
  }
  return c;
}

GateFit calibrate_gate(const std::vector<GateSample>& samples, double target) {
  if (!(target > 0.0 && target <= 1.0))
    throw std::invalid_argument("precision target must be in (0, 1], got " + std::to_string(target));
  GateFit fit;
  fit.target = target;
  fit.sequences = sequences_of(samples);
  GateCounts base;  // queries and with_pose, the same for every gate
  std::vector<const GateSample*> posed;
  for (const auto& s : samples) {
    ++base.queries;
    if (s.has_pose) ++base.with_pose, posed.push_back(&s);
  }
  fit.counts = base;
  fit.best_counts = base;
  if (posed.empty()) return fit;
  // Ratio descending, non-finite first: every gate (a, b) passes a prefix of those with inliers >= a.
  auto key = [](const GateSample* s) {
    return std::isfinite(s->inlier_ratio) ? s->inlier_ratio : std::numeric_limits<double>::infinity();
  };
  std::sort(posed.begin(), posed.end(), [&](const GateSample* a, const GateSample* b) { return key(a) > key(b); });
  std::vector<int> inlier_values;
  for (const GateSample* s : posed) inlier_values.push_back(s->inliers);
  std::sort(inlier_values.begin(), inlier_values.end());
  inlier_values.erase(std::unique(inlier_values.begin(), inlier_values.end()), inlier_values.end());

  auto consider = [&](const GateThresholds& g, int passed, int correct) {
    GateCounts c = base;
    c.passed = passed, c.correct = correct;
    if (passed == 0) return;
    if (meets(c, target)) {
      bool better = !fit.reachable || c.passed > fit.counts.passed;
      if (fit.reachable && c.passed == fit.counts.passed)
        better = c.correct > fit.counts.correct || (c.correct == fit.counts.correct && larger_thresholds(g, fit.gate));
      if (better) fit.reachable = true, fit.gate = g, fit.counts = c;
    }
    bool best = !fit.has_best;
    if (fit.has_best) {
      const int p = compare_precision(c, fit.best_counts);
      best = p > 0 || (p == 0 && (c.passed > fit.best_counts.passed ||
                                  (c.passed == fit.best_counts.passed && larger_thresholds(g, fit.best_gate))));
    }
    if (best) fit.has_best = true, fit.best_gate = g, fit.best_counts = c;
  };

  std::vector<const GateSample*> sub;
  for (const int a : inlier_values) {
    sub.clear();
    for (const GateSample* s : posed)
      if (s->inliers >= a) sub.push_back(s);
    int passed = 0, correct = 0;
    bool any_finite = false;
    double smallest = 0;
    for (std::size_t i = 0; i < sub.size(); ++i) {
      ++passed;
      if (sub[i]->correct) ++correct;
      const double r = key(sub[i]);
      if (!std::isfinite(r)) continue;  // passed by every ratio threshold
      // The gate (a, r) passes everything up to the last sample of this ratio value.
      if (i + 1 < sub.size() && key(sub[i + 1]) == r) continue;
      any_finite = true;
      smallest = r;
      consider({a, r}, passed, correct);
    }
    // Ratio 0 passes every sample with inliers >= a: the set of the smallest observed ratio when
    // that is 0 or more (then only a tie-break), the only candidate when no ratio is finite.
    if (!any_finite || smallest < 0.0) {
      int p0 = 0, c0 = 0;
      for (const GateSample* s : sub)
        if (gate_passes({a, 0.0}, *s)) ++p0, c0 += s->correct ? 1 : 0;
      consider({a, 0.0}, p0, c0);
    }
  }
  if (!fit.reachable) fit.gate = {}, fit.counts = base;
  return fit;
}

LeaveOneOut leave_one_sequence_out(const std::vector<GateSample>& samples, double target) {
  const auto seqs = sequences_of(samples);
  if (seqs.size() < 2)
    throw std::invalid_argument("leave-one-sequence-out needs results of at least 2 sequences, got " +
                                std::to_string(seqs.size()));
  LeaveOneOut out;
  for (const auto& name : seqs) {
    std::vector<GateSample> train, test;
    for (const auto& s : samples) (s.sequence == name ? test : train).push_back(s);
    HeldOutFold f;
    f.sequence = name;
    f.fit = calibrate_gate(train, target);
    if (f.fit.reachable) {
      f.held_out = apply_gate(f.fit.gate, test);
    } else {  // no gate could be set: nothing is answered ok
      for (const auto& s : test) ++f.held_out.queries, f.held_out.with_pose += s.has_pose ? 1 : 0;
    }
    out.pooled += f.held_out;
    out.folds.push_back(std::move(f));
  }
  return out;
}

std::vector<GateSample> gate_samples(const std::vector<ResultRow>& rows, const Dataset& dataset,
                                     const GateCriterion& criterion, const std::string& source) {
  if (!(criterion.t_m > 0) || !(criterion.r_deg > 0))
    throw std::invalid_argument("success criterion must be positive (m, deg)");
  const auto qs = match_to_ground_truth(rows, dataset, source, /*score_low_confidence=*/true);
  std::vector<GateSample> out;
  out.reserve(rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    GateSample s;
    s.sequence = rows[i].sequence;
    s.index = rows[i].index;
    s.has_pose = !qs[i].failed;
    s.inliers = rows[i].inliers;
    s.inlier_ratio = rows[i].inlier_ratio;
    s.correct = s.has_pose && qs[i].t_err <= criterion.t_m && qs[i].r_err <= criterion.r_deg;
    out.push_back(s);
  }
  return out;
}

nlohmann::json gate_report_json(const GateReportInput& in) {
  using nlohmann::json;
  const GateFit& f = in.fit;
  json j;
  j["dataset"] = in.dataset;
  j["results"] = in.results;
  j["date"] = in.date;
  j["target_precision"] = f.target;
  j["criterion"] = {{"t_m", in.criterion.t_m}, {"r_deg", in.criterion.r_deg}};
  j["sequences"] = f.sequences;
  j["reachable"] = f.reachable;
  j["gate"] = f.reachable ? thresholds_json(f.gate) : json(nullptr);
  j["precision"] = number_or_null(f.reachable ? f.counts.precision() : kNaN);
  j["coverage"] = number_or_null(f.reachable ? f.counts.coverage() : kNaN);
  j["counts"] = counts_json(f.counts);
  json best = nullptr;
  if (f.has_best) {
    best = thresholds_json(f.best_gate);
    best["precision"] = number_or_null(f.best_counts.precision());
    best["coverage"] = number_or_null(f.best_counts.coverage());
    best["counts"] = counts_json(f.best_counts);
  }
  j["best_precision"] = best;
  if (f.reachable) {
    j["message"] = "gate reaches the target";
  } else if (!f.has_best) {
    j["message"] = "no gate: no query has a pose";
  } else {
    j["message"] = "no gate reaches precision " + ratio_str(f.target) + "; the best reachable is " +
                   pct(f.best_counts.precision()) + " (" + gate_str(f.best_gate) + ", coverage " +
                   pct(f.best_counts.coverage()) + ")";
  }
  if (in.loo) {
    json folds = json::array();
    for (const auto& fold : in.loo->folds) {
      folds.push_back({{"sequence", fold.sequence},
                       {"calibrated_on", fold.fit.sequences},
                       {"reachable", fold.fit.reachable},
                       {"gate", fold.fit.reachable ? thresholds_json(fold.fit.gate) : json(nullptr)},
                       {"precision", number_or_null(fold.held_out.precision())},
                       {"coverage", number_or_null(fold.held_out.coverage())},
                       {"counts", counts_json(fold.held_out)}});
    }
    j["leave_one_sequence_out"] = {{"folds", folds},
                                   {"pooled",
                                    {{"precision", number_or_null(in.loo->pooled.precision())},
                                     {"coverage", number_or_null(in.loo->pooled.coverage())},
                                     {"counts", counts_json(in.loo->pooled)}}}};
  }
  return j;
}

std::string gate_report_markdown(const GateReportInput& in, const std::string& title) {
  const GateFit& f = in.fit;
  std::string s = "### " + title + "\n\n";
  s += "Gate: `ok` when inliers >= min_inliers and inlier ratio >= min_inlier_ratio; target precision " +
       pct(f.target) + " within (" + ratio_str(in.criterion.t_m) + " m, " + ratio_str(in.criterion.r_deg) +
       "°); coverage = queries passed as `ok` / all queries (no pose = not passed).\n\n";
  if (in.loo) {
    s += "Held out (each sequence gated by the thresholds fitted on the others):\n\n";
    s +=
        "| sequence | gate (fitted on the others) | precision | coverage | passed / queries |\n|---|---|---|---|---|\n";
    for (const auto& fold : in.loo->folds) {
      s += "| " + fold.sequence + " | " + (fold.fit.reachable ? gate_str(fold.fit.gate) : "none reaches the target") +
           " | " + pct(fold.held_out.precision()) + " | " + pct(fold.held_out.coverage()) + " | " +
           std::to_string(fold.held_out.passed) + " / " + std::to_string(fold.held_out.queries) + " |\n";
    }
    s += "| pooled | | " + pct(in.loo->pooled.precision()) + " | " + pct(in.loo->pooled.coverage()) + " | " +
         std::to_string(in.loo->pooled.passed) + " / " + std::to_string(in.loo->pooled.queries) + " |\n\n";
  }
  std::string seqs;
  for (const auto& q : f.sequences) seqs += (seqs.empty() ? "" : ", ") + q;
  if (f.reachable) {
    s += "Fitted on all of " + seqs + ": " + gate_str(f.gate) + " (precision " + pct(f.counts.precision()) +
         ", coverage " + pct(f.counts.coverage()) + ", " + std::to_string(f.counts.passed) + " / " +
         std::to_string(f.counts.queries) + " passed).\n";
  } else if (f.has_best) {
    s += "Fitted on all of " + seqs + ": no gate reaches the target; the most precise passes " +
         std::to_string(f.best_counts.passed) + " / " + std::to_string(f.best_counts.queries) + " at precision " +
         pct(f.best_counts.precision()) + " (" + gate_str(f.best_gate) + ").\n";
  } else {
    s += "Fitted on all of " + seqs + ": no gate (no query has a pose).\n";
  }
  return s;
}

}  // namespace reloc::eval
