#pragma once
// A training job's configuration: profile defaults (paper values for `paper`), then a JSON config
// file, then command-line overrides. Torch-free so the CLI and the DDS service compile fast.
// Unknown keys are rejected at every level so a typo never silently falls back to a default.
#include <array>
#include <cstdint>
#include <limits>
#include <utility>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "reloc/io/config_fields.hpp"

namespace reloc::trainer {

// What a job runs: one stage, or 0 (when it has pre-training sets), 1 and 2 in turn.
enum class Stage { k0, k1, k2, kAll };
enum class GlobalHead { kReloc, kLightloc };  // the paper's context token | LightLoc's classifier
enum class Device { kCpu, kCuda };
// "fixed": voxel_size and the Localizer's thresholds. "auto": stage 1 chooses them from the training
// scans (trainer/src/scene_geometry.hpp; thresholds = the 8 x voxel cell) and writes them into the
// scene bundle; stage 2 reuses stage 1's. Stage 0 always uses voxel_size.
enum class SceneGeometryMode { kFixed, kAuto };

// One stage's optimisation settings. lr follows a one-cycle schedule between lr_max / div and
// lr_max (div = lr_max / lr_min).
struct StageConfig {
  int epochs = 1;
  int batch = 8;
  double lr_min = 5e-4;
  double lr_max = 5e-3;
  double weight_decay = 1e-2;
  double warmup = 0.3;
  double grad_clip = 0.0;
  double final_div = 1.0;
};

template <class Self, class Visit, FieldsOf<Self, StageConfig> = 0>  // reloc/io/config_fields.hpp
void visit_fields(Self& s, Visit&& v) {
  v(Field{"epochs", "", "passes over the training scans"}, s.epochs, Range{1, 100000});
  v(Field{"batch", "", "scans per optimisation step"}, s.batch, Range{1, 100000});
  v(Field{"lr_min", "", "one-cycle lower learning rate"}, s.lr_min, Range{0, 10, true});
  v(Field{"lr_max", "", "one-cycle peak learning rate"}, s.lr_max, Range{0, 10, true});
  v(Field{"weight_decay", "", "AdamW weight decay"}, s.weight_decay, Range{0});
  v(Field{"warmup", "", "fraction of the steps spent warming up"}, s.warmup, Range{0, 1, false, true});
  v(Field{"grad_clip", "", "max gradient norm (0 = off)"}, s.grad_clip, Range{0});
  // torch's OneCycleLR (the reference) starts at max_lr / div_factor (25) and ends at that /
  // final_div_factor (1e4); 1 = back to lr_min.
  v(Field{"final_div", "", "the cosine decay ends at lr_min / final_div"}, s.final_div, Range{1, 1e8});
}

struct AugmentConfig {
  double p_yaw = 0.5, yaw_deg = 10.0;  // p = 0.5 yaw +-10 deg
  double p_shift = 0.5, shift_m = 1.0;  // p = 0.5 each of x and y shifted +-1 m
};

template <class Self, class Visit, FieldsOf<Self, AugmentConfig> = 0>
void visit_fields(Self& s, Visit&& v) {
  v(Field{"p_yaw", "", "probability of a yaw rotation"}, s.p_yaw, Range{0, 1});
  v(Field{"yaw_deg", "", "yaw drawn in +-this (deg)"}, s.yaw_deg, Range{0, 180});
  v(Field{"p_shift", "", "probability of each of the x and y shifts"}, s.p_shift, Range{0, 1});
  v(Field{"shift_m", "", "shift drawn in +-this (m)"}, s.shift_m, Range{0});
}

// Each field is documented once, in the table below it (visit_fields).
struct JobConfig {
  Stage stage = Stage::kAll;
  std::string profile = "cpu";  // tiny | cpu | paper
  std::vector<std::string> datasets;
  std::vector<std::string> backbone_datasets;
  std::string out;
  std::string scene;
  std::string backbone;
  std::string stage1_bundle;
  GlobalHead global_head = GlobalHead::kReloc;
  bool lfe = true;
  int clusters = 25;
  Device device = Device::kCpu;
  int threads = 0;
  uint64_t seed = 0;
  bool resume = false;
  bool progress = true;
  float voxel_size = 0.25f;
  SceneGeometryMode scene_geometry = SceneGeometryMode::kFixed;
  int scan_step = 1;
  int max_scans = 0;
  double cache_mem_gb = 8.0;
  int aug_variants = 4;
  int stage1_aug_variants = 0;
  std::string probe_dataset;
  bool lfe_feature_scale = true;
  std::string stage0_init;
  double stage0_segment_m = 50.0;
  StageConfig stage0, stage1, stage2;
  int samples_per_scan = 256;
  int lfe_context_cells = 0;
  int regressor_width = 0;
  std::string coord_prior;
  double global_noise = -1.0;
  double pose_beta = 100.0;
  double barlow_weight = 1e-4;
  double barlow_lambda = 5e-3;
  int positives = 3;
  double label_smoothing = 0.1;
  AugmentConfig augment;

  nlohmann::json to_json() const;
  // Strict: unknown keys, wrong types and bad values throw std::invalid_argument naming the key.
  static JobConfig from_json(const nlohmann::json& j, const std::string& context = "config");
  // Defaults for a profile (the paper's epochs/batches/lr for `paper`, scaled for cpu and tiny).
  static JobConfig defaults(const std::string& profile);
  // Empty when valid, else the first problem.
  std::string validate() const;
  bool runs(int stage_index) const { return stage == Stage::kAll || static_cast<int>(stage) == stage_index; }
};

// The one definition of each field: JSON key, command-line flag, help line, valid range.
template <class Self, class Visit, FieldsOf<Self, JobConfig> = 0>
void visit_fields(Self& c, Visit&& v) {
  v(Field{"stage", "--stage", "0 | 1 | 2 | all"}, c.stage);
  v(Field{"profile", "--profile", "tiny | cpu | paper"}, c.profile);
  v(Field{"datasets", "--dataset", "dataset dir (repeat; stage 0: pre-training scenes; 1/2: the scene)"}, c.datasets);
  v(Field{"backbone_datasets", "--backbone-dataset", "stage all: scenes stage 0 pre-trains on (repeat)"},
    c.backbone_datasets);
  v(Field{"out", "--out", "output directory"}, c.out);
  v(Field{"scene", "--scene", "scene name (default: the dataset's name)"}, c.scene);
  v(Field{"backbone", "--backbone", "backbone bundle for stages 1/2 (default OUT/backbone.safetensors)"}, c.backbone);
  v(Field{"stage1_bundle", "--stage1-bundle",
          "stage 2: the stage-1 bundle to build on (default OUT/<scene>.stage1.safetensors)"},
    c.stage1_bundle);
  v(Field{"global_head", "--global", "reloc | lightloc"}, c.global_head);
  v(Field{"lfe", "--no-lfe", "stage 2 without the local feature enhancement (ablation)"}, c.lfe);
  v(Field{"clusters", "--clusters", "lightloc: k-means clusters on training positions"}, c.clusters, Range{2, 100000});
  v(Field{"device", "--device", "cpu | cuda"}, c.device);
  v(Field{"threads", "--threads", "torch threads (0 = all cores)"}, c.threads, Range{0, 1024});
  v(Field{"seed", "--seed", "seed"}, c.seed);
  v(Field{"resume", "--resume", "continue from the last checkpoint in OUT/checkpoints"}, c.resume);
  v(Field{"progress", "--no-progress", "no progress bar"}, c.progress);
  // Stage 0 trains the backbone at it; stages 1/2 check the backbone's; the scene's when fixed.
  v(Field{"voxel_size", "", "voxel size (m)"}, c.voxel_size, Range{0, 10, true});
  v(Field{"scene_geometry", "", "fixed | auto: the scene's voxel and solver thresholds"}, c.scene_geometry);
  v(Field{"scan_step", "--scan-step", "use every n-th training scan"}, c.scan_step, Range{1});
  v(Field{"max_scans", "--max-scans", "cap on training scans per dataset (0 = all)"}, c.max_scans, Range{0});
  v(Field{"cache_mem_gb", "", "feature cache in memory up to this (GiB), then on disk"}, c.cache_mem_gb, Range{0});
  v(Field{"aug_variants", "--aug-variants",
          "stage 2: cached augmented feature variants per scan (0 = recompute the backbone every epoch)"},
    c.aug_variants, Range{0, 64});
  v(Field{"stage1_aug_variants", "",
          "stage 1: cached augmented variants per scan besides the plain one, one drawn per scan and step"},
    c.stage1_aug_variants, Range{0, 64});
  v(Field{"probe_dataset", "", "stage 0: held-out scene for the per-epoch feature probe"}, c.probe_dataset);
  // false: beta alone, as before; an ablation.
  v(Field{"lfe_feature_scale", "", "stage 2: LFE step = beta x the features' RMS norm"}, c.lfe_feature_scale);
  // A warm restart: backbone and heads from the checkpoint, a fresh optimizer and schedule.
  v(Field{"stage0_init", "", "stage 0: start from this earlier stage-0 checkpoint (\"\" = random init)"},
    c.stage0_init);
  v(Field{"stage0_segment_m", "", "stage 0: a throw-away head per this much travel of each drive (0 = one per drive)"},
    c.stage0_segment_m, Range{0, 1e5});
  v(Field{"stage0", "", "stage 0 optimisation"}, c.stage0);
  v(Field{"stage1", "", "stage 1 optimisation"}, c.stage1);
  v(Field{"stage2", "", "stage 2 optimisation"}, c.stage2);
  v(Field{"samples_per_scan", "", "stage 2: voxels sampled per scan after the LFE"}, c.samples_per_scan, Range{1});
  // The LFE's keys/values per training scan: a random subset (key dropout) costs attention in
  // proportion; the server still attends over every cell.
  v(Field{"lfe_context_cells", "",
          "stage 2: cells per scan the LFE attends over while training, the sampled ones among them (0 = all)"},
    c.lfe_context_cells, Range{0});
  // The scene's own size: the backbone does not depend on it, so scenes of one backbone may differ.
  v(Field{"regressor_width", "", "stage 2: the scene regressor's width (0 = the profile's)"}, c.regressor_width,
    Range{0, 16384});
  v(Field{"coord_prior", "",
          "stage 2: none | pose_head: the regressor predicts offsets from the stage-1 pose's placement (\"\" = the "
          "profile's)"},
    c.coord_prior);
  v(Field{"global_noise", "", "stage 2: std of the N(0, s) noise on the unit global descriptor (< 0 = the profile's)"},
    c.global_noise, Range{-std::numeric_limits<double>::infinity(), 10});
  v(Field{"pose_beta", "", "stage 1 loss: L1(t) + beta L1(log q)"}, c.pose_beta, Range{0});
  v(Field{"barlow_weight", "", "stage 1: Barlow Twins loss weight"}, c.barlow_weight, Range{0});
  v(Field{"barlow_lambda", "", "stage 1: Barlow Twins off-diagonal weight"}, c.barlow_lambda, Range{0});
  v(Field{"positives", "", "stage 1: positives per anchor, one per other training sequence"}, c.positives,
    Range{0, 16});
  v(Field{"label_smoothing", "", "lightloc: cross-entropy label smoothing"}, c.label_smoothing,
    Range{0, 1, false, true});
  v(Field{"augment", "", "augmentation"}, c.augment);
}

// Applies "a.b.c=value" overrides (value parsed as JSON, else taken as a string) to a config JSON.
// Throws std::invalid_argument for malformed entries.
void apply_override(nlohmann::json& j, const std::string& assignment);

// profile defaults <- config file (optional) <- overrides JSON (merged) ; validated.
JobConfig resolve_config(const std::string& profile, const std::string& config_file, const nlohmann::json& overrides);

}  // namespace reloc::trainer

namespace reloc {
template <>
struct EnumNames<trainer::Stage> {
  static constexpr std::array<std::pair<trainer::Stage, const char*>, 4> names{
      {{trainer::Stage::k0, "0"}, {trainer::Stage::k1, "1"}, {trainer::Stage::k2, "2"}, {trainer::Stage::kAll, "all"}}};
};
template <>
struct EnumNames<trainer::GlobalHead> {
  static constexpr std::array<std::pair<trainer::GlobalHead, const char*>, 2> names{
      {{trainer::GlobalHead::kReloc, "reloc"}, {trainer::GlobalHead::kLightloc, "lightloc"}}};
};
template <>
struct EnumNames<trainer::Device> {
  static constexpr std::array<std::pair<trainer::Device, const char*>, 2> names{
      {{trainer::Device::kCpu, "cpu"}, {trainer::Device::kCuda, "cuda"}}};
};
template <>
struct EnumNames<trainer::SceneGeometryMode> {
  static constexpr std::array<std::pair<trainer::SceneGeometryMode, const char*>, 2> names{
      {{trainer::SceneGeometryMode::kFixed, "fixed"}, {trainer::SceneGeometryMode::kAuto, "auto"}}};
};
}  // namespace reloc
