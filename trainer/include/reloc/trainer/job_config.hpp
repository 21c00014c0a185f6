#pragma once
// A training job's configuration: profile defaults (paper values for `paper`), then a JSON config
// file, then command-line overrides. Torch-free so the CLI and the DDS service compile fast.
// Unknown keys are rejected at every level so a typo never silently falls back to a default.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace reloc::trainer {

// One stage's optimisation settings. lr follows a one-cycle schedule between lr_max / div and
// lr_max (div = lr_max / lr_min).
struct StageConfig {
  int epochs = 1;
  int batch = 8;  // scans per optimisation step
  double lr_min = 5e-4;
  double lr_max = 5e-3;
  double weight_decay = 1e-2;  // AdamW
  double warmup = 0.3;  // fraction of the steps spent warming up
  double grad_clip = 0.0;  // max gradient norm; 0 = off
  // The cosine decay ends at lr_min / final_div. torch's OneCycleLR (the reference) starts at
  // max_lr / div_factor (25) and ends at that / final_div_factor (1e4); 1 = back to lr_min.
  double final_div = 1.0;
};

struct AugmentConfig {
  double p_yaw = 0.5, yaw_deg = 10.0;  // p = 0.5 yaw +-10 deg
  double p_shift = 0.5, shift_m = 1.0;  // p = 0.5 each of x and y shifted +-1 m
};

struct JobConfig {
  std::string stage = "all";  // "0", "1", "2", "all"
  std::string profile = "cpu";  // tiny | cpu | paper
  std::vector<std::string> datasets;  // stage 0: pre-training sets; 1/2: the scene
  std::vector<std::string> backbone_datasets;  // stage "all": what stage 0 pre-trains on
  std::string out;  // output directory
  std::string scene;  // scene name (default: the dataset's name)
  std::string backbone;  // stages 1/2: backbone bundle (default out/backbone.safetensors)
  std::string stage1_bundle;  // stage 2: the stage-1 bundle it builds on (default
      // out/<scene>.stage1.safetensors)
  std::string global_head = "reloc";  // reloc | lightloc
  bool lfe = true;
  int clusters = 25;  // lightloc: k-means clusters on training positions
  std::string device = "cpu";
  int threads = 0;  // 0 = all cores
  uint64_t seed = 0;
  bool resume = false;
  bool progress = true;
  float voxel_size = 0.25f;  // m: stage 0 trains the backbone at it, stages 1/2
      // check the backbone's; the scene's when "fixed"
  // The scene's voxel size and solver thresholds. "fixed": voxel_size, the Localizer's thresholds
  // (as before; every profile's default). "auto": stage 1 chooses them from the training scans
  // (trainer/src/scene_geometry.hpp; thresholds = the 8 x voxel cell) and writes them into the
  // scene bundle; stage 2 reuses stage 1's. Stage 0 always uses voxel_size.
  std::string scene_geometry = "fixed";
  int scan_step = 1;  // use every n-th training scan
  int max_scans = 0;  // cap on training scans per dataset (0 = all)
  double cache_mem_gb = 8.0;  // feature cache in memory up to this, then on disk
  int aug_variants = 4;  // stage 2: cached augmented feature variants per scan
      // (0 = recompute the backbone every epoch)
  int stage1_aug_variants = 0;  // stage 1: cached augmented variants per scan besides the
      // un-augmented one, one drawn per scan and step (0 = none)
  std::string probe_dataset;  // stage 0: held-out scene for the per-epoch feature probe
  bool lfe_feature_scale = true;  // stage 2: LFE step = beta x the features' RMS norm (false:
      // beta alone, as before; an ablation)
  std::string stage0_init;  // stage 0: start from the weights (backbone and heads) of
      // this earlier stage-0 checkpoint, with a fresh optimizer
      // and schedule (a warm restart; "" = random init)
  double stage0_segment_m = 50.0;  // stage 0: a throw-away head per this much travel of
      // each drive (0 = one per drive)
  StageConfig stage0, stage1, stage2;
  int samples_per_scan = 256;  // stage 2: voxels sampled per scan after the LFE
  double global_noise = -1.0;  // stage 2: std of the N(0, s) noise on the unit global
      // descriptor while training (< 0 = the profile's value)
  double pose_beta = 100.0;  // L1(t) + beta L1(logq)
  double barlow_weight = 1e-4;
  double barlow_lambda = 5e-3;
  int positives = 3;  // per anchor, one per other training sequence
  double label_smoothing = 0.1;  // lightloc CE
  AugmentConfig augment;

  nlohmann::json to_json() const;
  // Strict: unknown keys, wrong types and bad values throw std::invalid_argument naming the key.
  static JobConfig from_json(const nlohmann::json& j, const std::string& context = "config");
  // Defaults for a profile (the paper's epochs/batches/lr for `paper`, scaled for cpu and tiny).
  static JobConfig defaults(const std::string& profile);
  // Empty when valid, else the first problem.
  std::string validate() const;
  bool runs(int stage_index) const { return stage == "all" || stage == std::to_string(stage_index); }
};

// Applies "a.b.c=value" overrides (value parsed as JSON, else taken as a string) to a config JSON.
// Throws std::invalid_argument for malformed entries.
void apply_override(nlohmann::json& j, const std::string& assignment);

// profile defaults <- config file (optional) <- overrides JSON (merged) ; validated.
JobConfig resolve_config(const std::string& profile, const std::string& config_file, const nlohmann::json& overrides);

}  // namespace reloc::trainer
