#pragma once
// The whole `reloc_eval` run as a function (the CLI and the bench driver call it): tables and
// CSV only; pictures come from tools/plot/reloc_plot.py.
#include <string>
#include <vector>

#include "reloc/eval/metrics.hpp"

namespace reloc::eval {

struct MethodInput {
  std::string name;
  std::string results_csv;
  std::string correspondences_csv;  // empty: none (run_eval also looks for <stem>.corr.csv)
};

// "NAME=FILE" -> {NAME, FILE}; a bare "FILE" is named by its stem. Throws std::invalid_argument.
MethodInput parse_method_arg(const std::string& arg);
// Every *.csv in dir except *.corr.csv, sorted by file name, named by stem.
std::vector<MethodInput> methods_from_dir(const std::string& dir);

struct EvalOptions {
  std::string dataset_root;
  std::vector<MethodInput> methods;
  std::string out_dir;
  float voxel_size = 0.25f;
  int stride = 8;
  // One more row per method, "NAME (incl. low_confidence)", scoring the poses the server flagged
  // as low confidence too: what the thresholds cost and what they protect against.
  bool with_low_confidence = false;
};

struct EvalOutput {
  std::vector<MethodEval> methods;
  std::string table_markdown;  // what table.md holds (also printed by the CLI)
  std::vector<std::string> files;  // everything written under out_dir
};

// Throws std::runtime_error / reloc::IoError with a clear message on bad input.
EvalOutput run_eval(const EvalOptions& opt);

}  // namespace reloc::eval
