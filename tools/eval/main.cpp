// reloc_eval: pose-error tables and CSV (the data of the pictures) of one or more methods' results CSVs against a
// dataset's ground truth. See tools/eval/README.md.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <iostream>

#include "reloc/io/log.hpp"
#include "reloc/eval/run.hpp"

int main(int argc, char** argv) {
  CLI::App app{"reloc_eval: localization accuracy tables and plot data (paper Tables 1-2, 4; Fig. 6/7)"};
  reloc::eval::EvalOptions opt;
  std::vector<std::string> method_args, corr_args;
  std::string results_dir, log_level;
  app.add_option("--dataset", opt.dataset_root, "dataset root (dataset.json)")->required();
  app.add_option("--method", method_args, "NAME=RESULTS.csv (repeatable)");
  app.add_option("--results-dir", results_dir, "every *.csv in DIR is a method named by its stem");
  app.add_option("--correspondences", corr_args,
                 "NAME=CORR.csv per-correspondence records (default: <results stem>.corr.csv)");
  app.add_option("--out", opt.out_dir, "output directory")->required();
  app.add_option("--voxel-size", opt.voxel_size, "voxel size of the model (m)")->capture_default_str();
  app.add_option("--stride", opt.stride, "output stride of the backbone")->capture_default_str();
  app.add_flag("--with-low-confidence", opt.with_low_confidence,
               "one more row per method scoring its low_confidence poses too");
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error");
  CLI11_PARSE(app, argc, argv);
  reloc::setup_logging(log_level, "reloc_eval");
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
