// `reloc_trainer run`: one job in this process. Exit codes: 0 done, 2 bad input (config, dataset),
// 3 training failed (e.g. NaN loss), 130 cancelled.
#include <CLI/CLI.hpp>

#include <iostream>
#include <memory>
#include <optional>

#include <spdlog/spdlog.h>

#include "commands.hpp"
#include "field_options.hpp"
#include "reloc/trainer/job.hpp"

namespace reloc::trainer {

namespace {

struct RunArgs {
  std::string config;
  std::vector<std::string> sets;
  // Shorthands over every stage the job runs (stageN.epochs and so on).
  std::optional<int> epochs, batch;
  std::optional<double> lr_min, lr_max;
  bool print_config = false;
  std::shared_ptr<nlohmann::json> fields = std::make_shared<nlohmann::json>(nlohmann::json::object());
};

int run(const RunArgs& a) {
  nlohmann::json ov = *a.fields;
  const std::string stage = ov.value("stage", std::string("all"));
  for (int s = 0; s <= 2; ++s) {
    if (stage != "all" && stage != std::to_string(s)) continue;
    const std::string k = "stage" + std::to_string(s);
    if (a.epochs) ov[k]["epochs"] = *a.epochs;
    if (a.batch) ov[k]["batch"] = *a.batch;
    if (a.lr_min) ov[k]["lr_min"] = *a.lr_min;
    if (a.lr_max) ov[k]["lr_max"] = *a.lr_max;
  }
  JobConfig cfg;
  try {
    for (const auto& s : a.sets) apply_override(ov, s);
    cfg = resolve_config("cpu", a.config, ov);
  } catch (const std::exception& e) {
    spdlog::error("invalid config: {}", e.what());
    return 2;
  }
  if (a.print_config) {
    std::cout << cfg.to_json().dump(2) << "\n";
    return 0;
  }
  try {
    const JobResult r = run_job(cfg);
    std::cout << (r.scene_path.empty() ? r.backbone_path : r.scene_path) << "\n";
    return 0;
  } catch (const JobError& e) {
    spdlog::error("{}", e.what());
    return 2;
  } catch (const JobCancelled& e) {
    spdlog::error("{}", e.what());
    return 130;
  } catch (const std::exception& e) {
    spdlog::error("training failed: {}", e.what());
    return 3;
  }
}

}  // namespace

Command add_run_command(CLI::App& app) {
  auto a = std::make_shared<RunArgs>();
  CLI::App* c = app.add_subcommand("run", "run a training job locally");
  add_field_options(*c, JobConfig::defaults("cpu"), a->fields);
  c->add_option("--config", a->config, "JSON config (unknown keys rejected)");
  c->add_option("--epochs", a->epochs, "epochs of every stage run");
  c->add_option("--batch", a->batch, "batch (scans) of every stage run");
  c->add_option("--lr-min", a->lr_min, "one-cycle lower lr of every stage run");
  c->add_option("--lr-max", a->lr_max, "one-cycle peak lr of every stage run");
  c->add_option("--set", a->sets, "override any config field: key.sub=value (repeat)");
  c->add_flag("--print-config", a->print_config, "print the resolved config and exit");
  return {c, [a] { return run(*a); }};
}

}  // namespace reloc::trainer
