// reloc_eval: pose-error tables and CSV (the data of the pictures) of one or more methods' results CSVs against a
// dataset's ground truth. See tools/eval/README.md.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <fstream>
#include <iostream>

#include "reloc/io/log.hpp"
#include "reloc/eval/gate.hpp"
#include "reloc/eval/column_stats.hpp"
#include "reloc/eval/run.hpp"

namespace {

struct GateArgs {
  std::string dataset, results, out, markdown, title = "Confidence gate";
  double target = 0.99;
  reloc::eval::GateCriterion criterion;
  bool loo = false;
};

void write_text(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  if (!f || !(f << text)) throw std::runtime_error(path + ": cannot write");
}

// `reloc_eval calibrate-gate`: exit 0 with a gate, 3 when no gate reaches the target (JSON still
// written), 1 on bad input.
int calibrate_gate_command(const GateArgs& a) {
  using namespace reloc::eval;
  const reloc::Dataset ds = reloc::load_dataset(a.dataset);
  const auto rows = reloc::read_results_csv(a.results);
  if (rows.empty()) throw std::runtime_error(a.results + ": no result rows");
  const auto samples = gate_samples(rows, ds, a.criterion, a.results);
  for (const auto& seq : ds.sequences)
    for (const auto& s : samples)
      if (s.sequence == seq.name && seq.role == "train") {
        spdlog::warn("sequence {} is a training sequence: a gate calibrated on it is optimistic", seq.name);
        break;
      }
  GateReportInput in;
  in.dataset = a.dataset;
  in.results = a.results;
  in.criterion = a.criterion;
  in.date = reloc::utc_now_iso();
  in.fit = calibrate_gate(samples, a.target);
  LeaveOneOut loo;
  if (a.loo) {
    loo = leave_one_sequence_out(samples, a.target);
    in.loo = &loo;
  }
  const nlohmann::json j = gate_report_json(in);
  const std::string text = j.dump(2) + "\n";
  if (a.out.empty() || a.out == "-")
    std::cout << text;
  else
    write_text(a.out, text);
  if (!a.markdown.empty()) write_text(a.markdown, gate_report_markdown(in, a.title));
  if (!in.fit.reachable) {
    spdlog::error("{}", j["message"].get<std::string>());
    return 3;
  }
  spdlog::info("gate min_inliers {} min_inlier_ratio {}: precision {:.4f}, coverage {:.4f} ({} / {} queries)",
               in.fit.gate.min_inliers, in.fit.gate.min_inlier_ratio, in.fit.counts.precision(),
               in.fit.counts.coverage(), in.fit.counts.passed, in.fit.counts.queries);
  if (a.loo)
    spdlog::info("held out (leave one sequence out), pooled: precision {:.4f}, coverage {:.4f}", loo.pooled.precision(),
                 loo.pooled.coverage());
  return 0;
}

// `reloc_eval stats`: reloc::eval::column_stats as one JSON line, for the bench drivers.
int stats_command(const std::vector<std::string>& paths, const std::string& column) {
  const reloc::eval::ColumnStats st = reloc::eval::column_stats(paths, column);
  const auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  const nlohmann::json j = {{"column", column},   {"rows", st.rows},    {"n", st.n},         {"mean", num(st.mean)},
                            {"p50", num(st.p50)}, {"p90", num(st.p90)}, {"p99", num(st.p99)}};
  std::cout << j.dump() << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"reloc_eval: localization accuracy tables and plot data (paper Tables 1-2, 4; Fig. 6/7)"};
  reloc::eval::EvalOptions opt;
  std::vector<std::string> method_args, corr_args;
  std::string results_dir, log_level;
  // The tables are the default command (no subcommand); --dataset/--out are checked below.
  app.add_option("--dataset", opt.dataset_root, "dataset root (dataset.json)");
  app.add_option("--method", method_args, "NAME=RESULTS.csv (repeatable)");
  app.add_option("--results-dir", results_dir, "every *.csv in DIR is a method named by its stem");
  app.add_option("--correspondences", corr_args,
                 "NAME=CORR.csv per-correspondence records (default: <results stem>.corr.csv)");
  app.add_option("--out", opt.out_dir, "output directory");
  app.add_option("--voxel-size", opt.voxel_size, "voxel size of the model (m)")->capture_default_str();
  app.add_option("--stride", opt.stride, "output stride of the backbone")->capture_default_str();
  app.add_flag("--with-low-confidence", opt.with_low_confidence,
               "one more row per method scoring its low_confidence poses too");
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error");
  GateArgs gate;
  auto* cal = app.add_subcommand(
      "calibrate-gate",
      "choose the server's confidence gate (min_inliers, min_inlier_ratio): most queries answered ok with "
      "precision >= target; JSON out (exit 3: no gate reaches the target)");
  cal->add_option("--dataset", gate.dataset, "dataset root (dataset.json)")->required();
  cal->add_option("--results", gate.results, "one method's results CSV")->required();
  cal->add_option("--target", gate.target, "precision target: passed poses within the criterion")
      ->capture_default_str()
      ->check(CLI::Range(1e-6, 1.0));
  cal->add_option("--max-t", gate.criterion.t_m, "success criterion: translation error (m)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cal->add_option("--max-r", gate.criterion.r_deg, "success criterion: rotation error (deg)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cal->add_flag("--leave-one-out", gate.loo,
                "also the held-out estimate: each sequence gated by the thresholds fitted on the others");
  cal->add_option("--out", gate.out, "JSON file (default: stdout)");
  cal->add_option("--markdown", gate.markdown, "also a markdown section (bench results) into this file");
  cal->add_option("--title", gate.title, "heading of the markdown section")->capture_default_str();
  cal->add_option("--log-level", log_level, "trace|debug|info|warn|error");
  std::vector<std::string> stats_files;
  std::string stats_column;
  auto* stats = app.add_subcommand("stats", "mean and percentiles of one CSV column, as one JSON line");
  stats->add_option("csv", stats_files, "CSV file(s) with a header line")->required()->check(CLI::ExistingFile);
  stats->add_option("--column", stats_column, "column name, e.g. latency_ms or total_ms")->required();
  CLI11_PARSE(app, argc, argv);
  reloc::setup_logging(log_level, "reloc_eval");
  if (stats->parsed()) {
    try {
      return stats_command(stats_files, stats_column);
    } catch (const std::exception& e) {
      spdlog::error("{}", e.what());
      return 1;
    }
  }
  if (cal->parsed()) {
    try {
      return calibrate_gate_command(gate);
    } catch (const std::exception& e) {
      spdlog::error("{}", e.what());
      return 1;
    }
  }
  if (opt.dataset_root.empty() || opt.out_dir.empty()) {
    std::cerr << "reloc_eval: --dataset and --out are required (or a subcommand: calibrate-gate)\n" << app.help();
    return static_cast<int>(CLI::ExitCodes::RequiredError);  // as when CLI11 checked them
  }
  try {
    if (!results_dir.empty()) opt.methods = reloc::eval::methods_from_dir(results_dir);
    for (const auto& a : method_args) opt.methods.push_back(reloc::eval::parse_method_arg(a));
    for (const auto& a : corr_args) {
      const auto c = reloc::eval::parse_method_arg(a);
      bool found = false;
      for (auto& m : opt.methods)
        if (m.name == c.name) m.correspondences_csv = c.results_csv, found = true;
      if (!found) throw std::invalid_argument("--correspondences names unknown method '" + c.name + "'");
    }
    const auto out = reloc::eval::run_eval(opt);
    std::cout << out.table_markdown;
    spdlog::info("wrote {} files to {}", out.files.size(), opt.out_dir);
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
