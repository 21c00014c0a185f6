#include "reloc/trainer/job.hpp"

#include <chrono>
#include <filesystem>

#include <spdlog/spdlog.h>

#include "reloc/io/config.hpp"
#include "stages.hpp"

namespace reloc::trainer {

namespace fs = std::filesystem;

JobResult run_job(const JobConfig& c, const JobHooks& hooks) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::string err = c.validate();
  if (!err.empty()) throw JobError("invalid config: " + err);
  if (c.out.empty()) throw JobError("no output directory (--out DIR)");
  if (c.datasets.empty()) throw JobError("no dataset given (--dataset DIR)");
  for (const auto& d : c.datasets)
    if (!fs::is_directory(d)) throw JobError("dataset '" + d + "' does not exist or is not a directory");
  std::error_code ec;
  fs::create_directories(c.out, ec);
  if (ec) throw JobError("cannot create output directory '" + c.out + "': " + ec.message());
  setup_runtime(c);

  JobResult r;
  nlohmann::json stages = nlohmann::json::object();
  // Stage "all" with an explicit --backbone and no pre-training sets reuses that backbone.
  const bool do0 =
      c.stage == Stage::k0 || (c.stage == Stage::kAll && !(c.backbone_datasets.empty() && !c.backbone.empty()));
  JobConfig cc = c;
  if (do0) {
    StageOutput o = run_stage0(c, hooks);
    r.backbone_path = o.path;
    stages["stage0"] = {{"path", o.path}, {"losses", o.losses}};
    r.final_losses["stage0"] = o.losses;
    r.version = o.version;
    cc.backbone = o.path;
  }
  r.backbone_path = backbone_path(cc);
  if (c.runs(1)) {
    StageOutput o = run_stage1(cc, hooks);
    r.scene_path = r.stage1_path = o.path;
    r.scene = o.scene;
    r.version = o.version;
    stages["stage1"] = {{"path", o.path}, {"losses", o.losses}, {"metrics", o.metrics}};
    r.final_losses["stage1"] = o.losses;
  }
  if (c.runs(2)) {
    StageOutput o = run_stage2(cc, hooks);
    r.scene_path = o.path;
    r.scene = o.scene;
    r.version = o.version;
    stages["stage2"] = {{"path", o.path}, {"losses", o.losses}, {"metrics", o.metrics}};
    r.final_losses["stage2"] = o.losses;
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  nlohmann::json summary = {{"config", c.to_json()}, {"backbone", r.backbone_path}, {"scene_bundle", r.scene_path},
                            {"scene", r.scene},      {"version", r.version},        {"seconds", r.seconds},
                            {"stages", stages}};
  write_file_atomic((fs::path(c.out) / "job.json").string(), summary.dump(2) + "\n");
  spdlog::info("job done in {:.1f} s: {}", r.seconds, r.scene_path.empty() ? r.backbone_path : r.scene_path);
  return r;
}

}  // namespace reloc::trainer
