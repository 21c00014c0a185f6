// `reloc_trainer run`: one job in this process. Exit codes: 0 done, 2 bad input (config, dataset),
// 3 training failed (e.g. NaN loss), 130 cancelled.
#include <CLI/CLI.hpp>

#include <iostream>
#include <memory>

#include <spdlog/spdlog.h>

#include "commands.hpp"
#include "reloc/trainer/job.hpp"

namespace reloc::trainer {

namespace {

struct RunArgs {
  std::string stage = "all", profile = "cpu", config, out, scene, backbone, stage1_bundle, global_head, device;
  std::vector<std::string> datasets, backbone_datasets, sets;
  int epochs = 0, batch = 0, threads = -1, clusters = 0, aug_variants = -1, scan_step = 0, max_scans = -1;
  double lr_min = 0, lr_max = 0;
  long long seed = -1;
  bool no_lfe = false, resume = false, no_progress = false, print_config = false;
};

int run(const RunArgs& a, CLI::App& cmd) {
  nlohmann::json ov = nlohmann::json::object();
  ov["stage"] = a.stage;
  if (cmd.count("--profile")) ov["profile"] = a.profile;
  if (!a.datasets.empty()) ov["datasets"] = a.datasets;
  if (!a.backbone_datasets.empty()) ov["backbone_datasets"] = a.backbone_datasets;
  if (!a.out.empty()) ov["out"] = a.out;
  if (!a.scene.empty()) ov["scene"] = a.scene;
  if (!a.backbone.empty()) ov["backbone"] = a.backbone;
  if (!a.stage1_bundle.empty()) ov["stage1_bundle"] = a.stage1_bundle;
  if (!a.global_head.empty()) ov["global_head"] = a.global_head;
  if (!a.device.empty()) ov["device"] = a.device;
  if (a.no_lfe) ov["lfe"] = false;
  if (a.resume) ov["resume"] = true;
  if (a.no_progress) ov["progress"] = false;
  if (a.threads >= 0) ov["threads"] = a.threads;
  if (a.seed >= 0) ov["seed"] = a.seed;
  if (a.clusters > 0) ov["clusters"] = a.clusters;
  if (a.aug_variants >= 0) ov["aug_variants"] = a.aug_variants;
  if (a.scan_step > 0) ov["scan_step"] = a.scan_step;
  if (a.max_scans >= 0) ov["max_scans"] = a.max_scans;
  // Shorthands apply to every stage this job runs.
  for (int s = 0; s <= 2; ++s) {
    if (a.stage != "all" && a.stage != std::to_string(s)) continue;
    const std::string k = "stage" + std::to_string(s);
    if (a.epochs > 0) ov[k]["epochs"] = a.epochs;
    if (a.batch > 0) ov[k]["batch"] = a.batch;
    if (a.lr_min > 0) ov[k]["lr_min"] = a.lr_min;
    if (a.lr_max > 0) ov[k]["lr_max"] = a.lr_max;
  }
  JobConfig cfg;
  try {
    for (const auto& s : a.sets) apply_override(ov, s);
    cfg = resolve_config(a.profile, a.config, ov);
  } catch (const std::exception& e) {
    std::cerr << "reloc_trainer: invalid config: " << e.what() << "\n";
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
    std::cerr << "reloc_trainer: " << e.what() << "\n";
    return 2;
  } catch (const JobCancelled& e) {
    std::cerr << "reloc_trainer: " << e.what() << "\n";
    return 130;
  } catch (const std::exception& e) {
    std::cerr << "reloc_trainer: training failed: " << e.what() << "\n";
    return 3;
  }
}

}  // namespace

Command add_run_command(CLI::App& app) {
  auto a = std::make_shared<RunArgs>();
  CLI::App* c = app.add_subcommand("run", "run a training job locally");
  c->add_option("--stage", a->stage, "0 | 1 | 2 | all")->check(CLI::IsMember({"0", "1", "2", "all"}));
  c->add_option("--dataset", a->datasets, "dataset dir (repeat; stage 0: pre-training scenes)");
  c->add_option("--backbone-dataset", a->backbone_datasets, "stage all: scenes stage 0 pre-trains on (repeat)");
  c->add_option("--out", a->out, "output directory");
  c->add_option("--profile", a->profile, "tiny | cpu | paper");
  c->add_option("--config", a->config, "JSON config (unknown keys rejected)");
  c->add_option("--scene", a->scene, "scene name (default: the dataset's name)");
  c->add_option("--backbone", a->backbone, "backbone bundle for stages 1/2 (default OUT/backbone.safetensors)");
  c->add_option("--stage1-bundle", a->stage1_bundle,
                "stage 2: the stage-1 bundle to build on (default OUT/<scene>.stage1.safetensors)");
  c->add_option("--global", a->global_head, "reloc | lightloc");
  c->add_flag("--no-lfe", a->no_lfe, "stage 2 without the local feature enhancement (ablation)");
  c->add_flag("--resume", a->resume, "continue from the last checkpoint in OUT/checkpoints");
  c->add_option("--epochs", a->epochs, "epochs of every stage run");
  c->add_option("--batch", a->batch, "batch (scans) of every stage run");
  c->add_option("--lr-min", a->lr_min, "one-cycle lower lr of every stage run");
  c->add_option("--lr-max", a->lr_max, "one-cycle peak lr of every stage run");
  c->add_option("--threads", a->threads, "torch threads (0 = all cores)");
  c->add_option("--device", a->device, "cpu | cuda");
  c->add_option("--seed", a->seed, "seed");
  c->add_option("--clusters", a->clusters, "lightloc: k-means clusters");
  c->add_option("--aug-variants", a->aug_variants, "stage 2: cached augmented variants (0 = recompute)");
  c->add_option("--scan-step", a->scan_step, "use every n-th training scan");
  c->add_option("--max-scans", a->max_scans, "cap on training scans (0 = all)");
  c->add_option("--set", a->sets, "override any config field: key.sub=value (repeat)");
  c->add_flag("--no-progress", a->no_progress, "no progress bar");
  c->add_flag("--print-config", a->print_config, "print the resolved config and exit");
  return {c, [a, c] { return run(*a, *c); }};
}

}  // namespace reloc::trainer
