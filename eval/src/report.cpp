#include "reloc/eval/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <stdexcept>

namespace reloc::eval {
namespace {

constexpr const char* kDash = "—";

std::string fixed(double v, int decimals) {
  if (!std::isfinite(v)) return kDash;
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

std::string pct(double ratio) { return std::isfinite(ratio) ? fixed(100.0 * ratio, 0) : kDash; }

// Markdown cells must not break the table.
std::string md_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '|')
      out += "\\|";
    else if (c == '\n' || c == '\r')
      out += ' ';
    else
      out += c;
  }
  return out;
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

std::string csv_num(double v) {
  if (!std::isfinite(v)) return "nan";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

// Metrics of `m` for column `seq` ("average" = the average column); nullptr if it has none.
const SequenceMetrics* cell(const MethodEval& m, const std::string& seq) {
  if (seq == "average") return &m.average;
  for (const auto& s : m.sequences)
    if (s.sequence == seq) return &s;
  return nullptr;
}

std::string header(const std::vector<std::string>& cols, const std::string& first) {
  std::string h = "| " + first + " |", sep = "|---|";
  for (const auto& c : cols) {
    h += " " + (c == "average" ? std::string("Avg.") : "`" + md_escape(c) + "`") + " |";
    sep += "---|";
  }
  return h + "\n" + sep + "\n";
}

// Smallest value (rounded as printed) of `get` over methods in column `seq`.
template <class Get>
double column_best(const std::vector<MethodEval>& methods, const std::string& seq, Get get) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& m : methods)
    if (const auto* c = cell(m, seq); c && std::isfinite(get(*c)))
      best = std::min(best, std::round(get(*c) * 100.0) / 100.0);
  return best;
}

std::string bold_if(const std::string& s, bool b) { return b ? "**" + s + "**" : s; }

}  // namespace

std::vector<std::string> sequence_columns(const std::vector<MethodEval>& methods) {
  std::vector<std::string> cols;
  for (const auto& m : methods)
    for (const auto& s : m.sequences)
      if (std::find(cols.begin(), cols.end(), s.sequence) == cols.end()) cols.push_back(s.sequence);
  return cols;
}

namespace {

// A table with a row per method and a column per sequence plus the average; `text` writes one
// cell that exists, a dash stands for one that does not.
template <class CellText>
std::string per_sequence_table(const std::vector<MethodEval>& methods, CellText text) {
  auto cols = sequence_columns(methods);
  cols.push_back("average");
  std::string out = header(cols, "Method");
  for (const auto& m : methods) {
    out += "| " + md_escape(m.method) + " |";
    for (const auto& col : cols) {
      const auto* c = cell(m, col);
      out += c ? " " + text(*c, col) + " |" : std::string(" ") + kDash + " |";
    }
    out += "\n";
  }
  return out;
}

}  // namespace

std::string markdown_mean_table(const std::vector<MethodEval>& methods) {
  const bool mark = methods.size() > 1;
  return per_sequence_table(methods, [&](const SequenceMetrics& c, const std::string& col) {
    const double bt = column_best(methods, col, [](const SequenceMetrics& s) { return s.mean_t; });
    const double br = column_best(methods, col, [](const SequenceMetrics& s) { return s.mean_r; });
    const bool is_bt = mark && std::isfinite(c.mean_t) && std::round(c.mean_t * 100) / 100 == bt;
    const bool is_br = mark && std::isfinite(c.mean_r) && std::round(c.mean_r * 100) / 100 == br;
    return bold_if(fixed(c.mean_t, 2), is_bt) + " m / " + bold_if(fixed(c.mean_r, 2), is_br) + "°";
  });
}

std::string markdown_median_recall_table(const std::vector<MethodEval>& methods) {
  return per_sequence_table(methods, [](const SequenceMetrics& c, const std::string&) {
    return fixed(c.median_t, 2) + " m / " + fixed(c.median_r, 2) + "° · " + pct(c.recall[0]) + "/" + pct(c.recall[1]) +
           "/" + pct(c.recall[2]) + " %";
  });
}

std::string markdown_failure_latency_table(const std::vector<MethodEval>& methods) {
  std::string out =
      "| Method | queries | failures | latency p50 (ms) | p90 (ms) | p99 (ms) |\n|---|---|---|---|---|---|\n";
  for (const auto& m : methods) {
    const auto& a = m.average;
    out += "| " + md_escape(m.method) + " | " + std::to_string(a.queries) + " | " + std::to_string(a.failures) + " | " +
           fixed(a.latency_p50, 1) + " | " + fixed(a.latency_p90, 1) + " | " + fixed(a.latency_p99, 1) + " |\n";
  }
  return out;
}

std::string markdown_per_class_table(const std::vector<std::string>& methods,
                                     const std::vector<std::vector<ClassStats>>& stats) {
  if (methods.size() != stats.size())
    throw std::invalid_argument("markdown_per_class_table: one stats list per method expected");
  // Row order: classes as first seen, the static/dynamic/all summaries last.
  std::vector<std::string> rows;
  const std::vector<std::string> summary = {"static", "dynamic", "all"};
  for (const auto& s : stats)
    for (const auto& c : s)
      if (std::find(rows.begin(), rows.end(), c.name) == rows.end() &&
          std::find(summary.begin(), summary.end(), c.name) == summary.end())
        rows.push_back(c.name);
  rows.insert(rows.end(), summary.begin(), summary.end());
  std::string out = "| Class |", sep = "|---|";
  for (const auto& m : methods) out += " " + md_escape(m) + " |", sep += "---|";
  out += "\n" + sep + "\n";
  for (const auto& r : rows) {
    out += "| " + md_escape(r) + " |";
    for (const auto& s : stats) {
      auto it = std::find_if(s.begin(), s.end(), [&](const ClassStats& c) { return c.name == r; });
      if (it == s.end() || it->count == 0) {
        out += std::string(" ") + kDash + " |";
        continue;
      }
      out += " " + fixed(it->median_error, 2) + " m / " + fixed(100.0 * it->inlier_ratio, 1) +
             " % (n=" + std::to_string(it->count) + ") |";
    }
    out += "\n";
  }
  return out;
}

std::string markdown_report(const std::vector<MethodEval>& methods, const std::vector<std::string>& class_methods,
                            const std::vector<std::vector<ClassStats>>& class_stats) {
  std::string out;
  out += "## Mean position / orientation error (m / °)\n\n" + markdown_mean_table(methods);
  out +=
      "\nOver successful queries (status ok with a pose); best of each column in bold; Avg. = "
      "mean of the per-sequence values.\n";
  out += "\n## Median error (m / °) · recall at (0.5 m, 1°) / (1 m, 2°) / (2 m, 5°)\n\n" +
         markdown_median_recall_table(methods);
  out += "\nRecalls count failed queries as misses.\n";
  out += "\n## Failures and latency\n\n" + markdown_failure_latency_table(methods);
  out += "\nA failure is a query without a pose or with a status other than ok.\n";
  if (!class_methods.empty()) {
    out += "\n## Median regression error / inlier ratio by class (m / %)\n\n" +
           markdown_per_class_table(class_methods, class_stats);
    out +=
        "\nClass of a correspondence = majority label of the scan points in its stride-8 cell; "
        "error = |pred - T_gt · cell|.\n";
  }
  return out;
}

void write_metrics_csv(const std::string& path, const std::vector<MethodEval>& methods) {
  std::ofstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot open for writing");
  f << "method,sequence,queries,failures,mean_t_m,median_t_m,mean_r_deg,median_r_deg,"
       "recall_0.5m_1deg,recall_1m_2deg,recall_2m_5deg,latency_p50_ms,latency_p90_ms,latency_p99_ms\n";
  for (const auto& m : methods) {
    std::vector<const SequenceMetrics*> rows;
    for (const auto& s : m.sequences) rows.push_back(&s);
    rows.push_back(&m.average);
    for (const auto* s : rows) {
      f << csv_field(m.method) << ',' << csv_field(s->sequence) << ',' << s->queries << ',' << s->failures << ','
        << csv_num(s->mean_t) << ',' << csv_num(s->median_t) << ',' << csv_num(s->mean_r) << ','
        << csv_num(s->median_r);
      for (double r : s->recall) f << ',' << csv_num(r);
      f << ',' << csv_num(s->latency_p50) << ',' << csv_num(s->latency_p90) << ',' << csv_num(s->latency_p99) << '\n';
    }
  }
  if (!f) throw std::runtime_error(path + ": write failed");
}

void write_per_class_csv(const std::string& path, const std::vector<std::string>& methods,
                         const std::vector<std::vector<ClassStats>>& stats) {
  std::ofstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot open for writing");
  f << "method,class,count,median_error_m,inlier_ratio\n";
  for (std::size_t i = 0; i < methods.size() && i < stats.size(); ++i)
    for (const auto& c : stats[i])
      f << csv_field(methods[i]) << ',' << csv_field(c.name) << ',' << c.count << ',' << csv_num(c.median_error) << ','
        << csv_num(c.inlier_ratio) << '\n';
  if (!f) throw std::runtime_error(path + ": write failed");
}

void write_queries_csv(const std::string& path, const std::vector<MethodEval>& methods) {
  std::ofstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot open for writing");
  f << "method,sequence,index,status,failed,t_err_m,r_err_deg,gt_x_m,gt_y_m,gt_z_m,est_x_m,est_y_m,est_z_m,"
       "latency_ms\n";
  for (const auto& m : methods)
    for (const auto& seq : m.queries)
      for (const auto& q : seq) {
        f << csv_field(m.method) << ',' << csv_field(q.sequence) << ',' << q.index << ',' << csv_field(q.status) << ','
          << (q.failed ? 1 : 0) << ',' << csv_num(q.t_err) << ',' << csv_num(q.r_err);
        for (int k = 0; k < 3; ++k) f << ',' << csv_num(q.gt_position[k]);
        for (int k = 0; k < 3; ++k) f << ',' << csv_num(q.est_position[k]);
        f << ',' << csv_num(q.latency_ms) << '\n';
      }
  if (!f) throw std::runtime_error(path + ": write failed");
}

void write_ground_truth_csv(const std::string& path, const Dataset& dataset,
                            const std::vector<std::string>& sequences) {
  std::ofstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot open for writing");
  f << "sequence,index,x_m,y_m,z_m\n";
  for (const auto& name : sequences) {
    const Sequence& s = dataset.sequence(name);
    for (std::size_t i = 0; i < s.T_world_lidar.size(); ++i) {
      const Eigen::Vector3d t = s.T_world_lidar[i].translation();
      f << csv_field(name) << ',' << i << ',' << csv_num(t.x()) << ',' << csv_num(t.y()) << ',' << csv_num(t.z())
        << '\n';
    }
  }
  if (!f) throw std::runtime_error(path + ": write failed");
}

}  // namespace reloc::eval
