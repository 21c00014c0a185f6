#include "reloc/eval/run.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <stdexcept>

#include "reloc/io/results_csv.hpp"
#include "reloc/eval/correspondences.hpp"
#include "reloc/eval/per_class.hpp"
#include "reloc/eval/report.hpp"

namespace fs = std::filesystem;

namespace reloc::eval {
namespace {

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string corr_sibling(const std::string& results_csv) {
  std::string stem = results_csv;
  if (ends_with(stem, ".csv")) stem.resize(stem.size() - 4);
  return stem + ".corr.csv";
}

}  // namespace

MethodInput parse_method_arg(const std::string& arg) {
  MethodInput m;
  const auto eq = arg.find('=');
  if (eq == std::string::npos) {
    m.results_csv = arg;
    m.name = fs::path(arg).stem().string();
  } else {
    m.name = arg.substr(0, eq);
    m.results_csv = arg.substr(eq + 1);
  }
  if (m.name.empty() || m.results_csv.empty())
    throw std::invalid_argument("--method expects NAME=RESULTS.csv, got '" + arg + "'");
  return m;
}

std::vector<MethodInput> methods_from_dir(const std::string& dir) {
  if (!fs::is_directory(dir)) throw std::runtime_error(dir + ": not a directory");
  std::vector<MethodInput> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string p = e.path().string();
    if (!e.is_regular_file() || !ends_with(p, ".csv") || ends_with(p, ".corr.csv")) continue;
    out.push_back({e.path().stem().string(), p, ""});
  }
  std::sort(out.begin(), out.end(),
            [](const MethodInput& a, const MethodInput& b) { return a.results_csv < b.results_csv; });
  if (out.empty()) throw std::runtime_error(dir + ": no results *.csv files");
  return out;
}

EvalOutput run_eval(const EvalOptions& opt) {
  if (opt.methods.empty()) throw std::invalid_argument("no methods given (--method or --results-dir)");
  if (opt.out_dir.empty()) throw std::invalid_argument("no output directory given (--out)");
  {
    std::map<std::string, int> names;
    for (const auto& m : opt.methods)
      if (++names[m.name] > 1) throw std::invalid_argument("method name '" + m.name + "' given twice");
  }
  const Dataset ds = load_dataset(opt.dataset_root);
  fs::create_directories(opt.out_dir);
  EvalOutput out;
  std::vector<std::string> class_methods;
  std::vector<std::vector<ClassStats>> class_stats;

  for (const auto& in : opt.methods) {
    const auto rows = read_results_csv(in.results_csv);
    if (rows.empty()) spdlog::warn("{}: no result rows", in.results_csv);
    out.methods.push_back(evaluate_method(in.name, rows, ds, in.results_csv));
    if (opt.with_low_confidence)
      out.methods.push_back(evaluate_method(in.name + " (incl. low_confidence)", rows, ds, in.results_csv, true));
    std::string corr = in.correspondences_csv;
    if (corr.empty() && fs::exists(corr_sibling(in.results_csv))) corr = corr_sibling(in.results_csv);
    if (!corr.empty()) {
      const auto recs = read_correspondences_csv(corr);
      const auto pc = evaluate_per_class(recs, ds, opt.voxel_size, opt.stride);
      spdlog::info("{}: {} correspondences over {} scans, {} without a labelled cell", corr, pc.records, pc.scans,
                   pc.unmatched);
      class_methods.push_back(in.name);
      class_stats.push_back(pc.stats);
    }
  }
  // Methods answered different query sets: their numbers are not comparable one to one.
  for (const auto& seq : sequence_columns(out.methods)) {
    std::map<int, std::vector<std::string>> by_count;
    for (const auto& m : out.methods)
      for (const auto& s : m.sequences)
        if (s.sequence == seq) by_count[s.queries].push_back(m.method);
    if (by_count.size() > 1) spdlog::warn("sequence {}: methods answered different numbers of queries", seq);
  }

  out.table_markdown = markdown_report(out.methods, class_methods, class_stats);
  const fs::path dir(opt.out_dir);
  auto put = [&](const fs::path& p) { out.files.push_back(p.string()); };
  {
    const fs::path p = dir / "table.md";
    std::ofstream f(p);
    if (!f || !(f << out.table_markdown)) throw std::runtime_error(p.string() + ": cannot write");
    put(p);
  }
  write_metrics_csv((dir / "metrics.csv").string(), out.methods);
  put(dir / "metrics.csv");
  if (!class_methods.empty()) {
    write_per_class_csv((dir / "per_class.csv").string(), class_methods, class_stats);
    put(dir / "per_class.csv");
  }
  // The pictures are drawn from these by tools/plot/reloc_plot.py (`reloc-plot eval OUT`).
  write_queries_csv((dir / "queries.csv").string(), out.methods);
  put(dir / "queries.csv");
  write_ground_truth_csv((dir / "ground_truth.csv").string(), ds, sequence_columns(out.methods));
  put(dir / "ground_truth.csv");
  return out;
}

}  // namespace reloc::eval
