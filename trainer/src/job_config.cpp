#include "reloc/trainer/job_config.hpp"

#include <cmath>
#include <stdexcept>

#include "reloc/io/config.hpp"

namespace reloc::trainer {

using nlohmann::json;

namespace {

json stage_to_json(const StageConfig& s) {
  return {{"epochs", s.epochs},
          {"batch", s.batch},
          {"lr_min", s.lr_min},
          {"lr_max", s.lr_max},
          {"weight_decay", s.weight_decay},
          {"warmup", s.warmup},
          {"grad_clip", s.grad_clip},
          {"final_div", s.final_div}};
}

StageConfig stage_from_json(const json& j, const std::string& ctx) {
  if (!j.is_object()) throw std::invalid_argument(ctx + ": expected an object");
  reject_unknown_keys(j, {"epochs", "batch", "lr_min", "lr_max", "weight_decay", "warmup", "grad_clip", "final_div"},
                      ctx);
  StageConfig s;
  get_if_present(j, "epochs", s.epochs, ctx);
  get_if_present(j, "batch", s.batch, ctx);
  get_if_present(j, "lr_min", s.lr_min, ctx);
  get_if_present(j, "lr_max", s.lr_max, ctx);
  get_if_present(j, "weight_decay", s.weight_decay, ctx);
  get_if_present(j, "warmup", s.warmup, ctx);
  get_if_present(j, "grad_clip", s.grad_clip, ctx);
  get_if_present(j, "final_div", s.final_div, ctx);
  return s;
}

std::string stage_problem(const StageConfig& s, const std::string& name) {
  if (s.epochs < 1 || s.epochs > 100000) return name + ".epochs must be in 1..100000";
  if (s.batch < 1 || s.batch > 100000) return name + ".batch must be in 1..100000";
  if (!(s.lr_min > 0) || !(s.lr_max >= s.lr_min) || !std::isfinite(s.lr_max))
    return name + ": need 0 < lr_min <= lr_max";
  if (!(s.weight_decay >= 0)) return name + ".weight_decay must be >= 0";
  if (!(s.warmup >= 0 && s.warmup < 1)) return name + ".warmup must be in [0, 1)";
  if (!(s.grad_clip >= 0)) return name + ".grad_clip must be >= 0";
  if (!(s.final_div >= 1 && s.final_div <= 1e8)) return name + ".final_div must be in [1, 1e8]";
  return "";
}

// Recursive merge: objects merge key by key, everything else replaces.
void merge(json& base, const json& over) {
  for (auto it = over.begin(); it != over.end(); ++it) {
    if (it->is_object() && base.contains(it.key()) && base[it.key()].is_object())
      merge(base[it.key()], *it);
    else
      base[it.key()] = *it;
  }
}

}  // namespace

json JobConfig::to_json() const {
  return {{"stage", stage},
          {"profile", profile},
          {"datasets", datasets},
          {"backbone_datasets", backbone_datasets},
          {"out", out},
          {"scene", scene},
          {"backbone", backbone},
          {"stage1_bundle", stage1_bundle},
          {"global_head", global_head},
          {"lfe", lfe},
          {"clusters", clusters},
          {"device", device},
          {"threads", threads},
          {"seed", seed},
          {"resume", resume},
          {"progress", progress},
          {"voxel_size", voxel_size},
          {"scene_geometry", scene_geometry},
          {"scan_step", scan_step},
          {"max_scans", max_scans},
          {"cache_mem_gb", cache_mem_gb},
          {"aug_variants", aug_variants},
          {"stage1_aug_variants", stage1_aug_variants},
          {"probe_dataset", probe_dataset},
          {"stage0_segment_m", stage0_segment_m},
          {"stage0_init", stage0_init},
          {"lfe_feature_scale", lfe_feature_scale},
          {"stage0", stage_to_json(stage0)},
          {"stage1", stage_to_json(stage1)},
          {"stage2", stage_to_json(stage2)},
          {"samples_per_scan", samples_per_scan},
          {"global_noise", global_noise},
          {"pose_beta", pose_beta},
          {"barlow_weight", barlow_weight},
          {"barlow_lambda", barlow_lambda},
          {"positives", positives},
          {"label_smoothing", label_smoothing},
          {"augment",
           {{"p_yaw", augment.p_yaw},
            {"yaw_deg", augment.yaw_deg},
            {"p_shift", augment.p_shift},
            {"shift_m", augment.shift_m}}}};
}

JobConfig JobConfig::from_json(const json& j, const std::string& ctx) {
  if (!j.is_object()) throw std::invalid_argument(ctx + ": expected a JSON object");
  reject_unknown_keys(j,
                      {"stage",
                       "profile",
                       "datasets",
                       "backbone_datasets",
                       "out",
                       "scene",
                       "backbone",
                       "stage1_bundle",
                       "global_head",
                       "lfe",
                       "clusters",
                       "device",
                       "threads",
                       "seed",
                       "resume",
                       "progress",
                       "voxel_size",
                       "scene_geometry",
                       "scan_step",
                       "max_scans",
                       "cache_mem_gb",
                       "aug_variants",
                       "stage1_aug_variants",
                       "probe_dataset",
                       "stage0_segment_m",
                       "stage0_init",
                       "lfe_feature_scale",
                       "stage0",
                       "stage1",
                       "stage2",
                       "samples_per_scan",
                       "global_noise",
                       "pose_beta",
                       "barlow_weight",
                       "barlow_lambda",
                       "positives",
                       "label_smoothing",
                       "augment"},
                      ctx);
  JobConfig c = defaults(j.value("profile", std::string("cpu")));
  get_if_present(j, "stage", c.stage, ctx);
  get_if_present(j, "profile", c.profile, ctx);
  get_if_present(j, "datasets", c.datasets, ctx);
  get_if_present(j, "backbone_datasets", c.backbone_datasets, ctx);
  get_if_present(j, "out", c.out, ctx);
  get_if_present(j, "scene", c.scene, ctx);
  get_if_present(j, "backbone", c.backbone, ctx);
  get_if_present(j, "stage1_bundle", c.stage1_bundle, ctx);
  get_if_present(j, "global_head", c.global_head, ctx);
  get_if_present(j, "lfe", c.lfe, ctx);
  get_if_present(j, "clusters", c.clusters, ctx);
  get_if_present(j, "device", c.device, ctx);
  get_if_present(j, "threads", c.threads, ctx);
  get_if_present(j, "seed", c.seed, ctx);
  get_if_present(j, "resume", c.resume, ctx);
  get_if_present(j, "progress", c.progress, ctx);
  get_if_present(j, "voxel_size", c.voxel_size, ctx);
  get_if_present(j, "scene_geometry", c.scene_geometry, ctx);
  get_if_present(j, "scan_step", c.scan_step, ctx);
  get_if_present(j, "max_scans", c.max_scans, ctx);
  get_if_present(j, "cache_mem_gb", c.cache_mem_gb, ctx);
  get_if_present(j, "aug_variants", c.aug_variants, ctx);
  get_if_present(j, "stage1_aug_variants", c.stage1_aug_variants, ctx);
  get_if_present(j, "probe_dataset", c.probe_dataset, ctx);
  get_if_present(j, "stage0_segment_m", c.stage0_segment_m, ctx);
  get_if_present(j, "stage0_init", c.stage0_init, ctx);
  get_if_present(j, "lfe_feature_scale", c.lfe_feature_scale, ctx);
  get_if_present(j, "samples_per_scan", c.samples_per_scan, ctx);
  get_if_present(j, "global_noise", c.global_noise, ctx);
  get_if_present(j, "pose_beta", c.pose_beta, ctx);
  get_if_present(j, "barlow_weight", c.barlow_weight, ctx);
  get_if_present(j, "barlow_lambda", c.barlow_lambda, ctx);
  get_if_present(j, "positives", c.positives, ctx);
  get_if_present(j, "label_smoothing", c.label_smoothing, ctx);
  // Stage objects merge over the profile's defaults so {"stage1": {"epochs": 3}} keeps the rest.
  using KeyStage = std::pair<const char*, StageConfig*>;
  for (auto [key, dst] :
       std::initializer_list<KeyStage>{{"stage0", &c.stage0}, {"stage1", &c.stage1}, {"stage2", &c.stage2}}) {
    if (!j.contains(key)) continue;
    json merged = stage_to_json(*dst);
    if (!j[key].is_object()) throw std::invalid_argument(ctx + "." + key + ": expected an object");
    merge(merged, j[key]);
    *dst = stage_from_json(merged, ctx + "." + key);
  }
  if (j.contains("augment")) {
    const json& a = j["augment"];
    if (!a.is_object()) throw std::invalid_argument(ctx + ".augment: expected an object");
    reject_unknown_keys(a, {"p_yaw", "yaw_deg", "p_shift", "shift_m"}, ctx + ".augment");
    get_if_present(a, "p_yaw", c.augment.p_yaw, ctx + ".augment");
    get_if_present(a, "yaw_deg", c.augment.yaw_deg, ctx + ".augment");
    get_if_present(a, "p_shift", c.augment.p_shift, ctx + ".augment");
    get_if_present(a, "shift_m", c.augment.shift_m, ctx + ".augment");
  }
  const std::string err = c.validate();
  if (!err.empty()) throw std::invalid_argument(ctx + ": " + err);
  return c;
}

JobConfig JobConfig::defaults(const std::string& profile) {
  JobConfig c;
  c.profile = profile;
  // Paper (section IV): stage 1 50 epochs batch 512; stage 2 25 epochs batch 256; AdamW; grad clip
  // 1.0 in stage 2. Stage 2's schedule is torch's OneCycleLR(max_lr=5e-3) with its defaults:
  // 5e-3/25 = 2e-4 -> 5e-3 -> 2e-4/1e4 (the reference's learning_rate_min is overwritten by it).
  c.stage1 = {50, 512, 5e-4, 5e-3, 1e-2, 0.3, 0.0};
  c.stage2 = {25, 256, 2e-4, 5e-3, 1e-2, 0.3, 1.0, 1e4};
  // Reference: augmentation drawn fresh every epoch in stage 1 too (pose target unchanged).
  c.stage1_aug_variants = 16;
  // Stage 0 has no paper value (the reference backbone is pre-trained elsewhere): SCR with a
  // throw-away head, gentler lr because the backbone has no normalisation layers.
  c.stage0 = {20, 8, 1e-4, 1e-3, 1e-2, 0.3, 1.0};
  // cpu/tiny train for hundreds of steps, not the paper's tens of thousands: with the paper's
  // rotation weight (100) the shared layers serve rotation and translation barely moves (tiny:
  // 7.3 -> 6.0 m after 40 epochs at 100, 7.3 -> 0.9 m at 1; bench/results/trainer.md).
  if (profile == "cpu" || profile == "tiny") c.pose_beta = 1.0;
  if (profile == "cpu") {
    // Sized for the bench scene on 2 cores in <= 30 min (bench/results/trainer.md).
    // Stage 2 is bound by the LFE's attention (0.7 s per 4 demo scans on 2 cores): small batches
    // buy optimiser steps, which is what a short run lacks (tiny: 5.4 m after 280 steps).
    c.stage0 = {2, 4, 1e-4, 1e-3, 1e-2, 0.3, 1.0};
    c.stage1 = {30, 64, 5e-4, 5e-3, 1e-2, 0.3, 0.0};
    // 120 epochs: 30 -> 60 took the quick bench's ReLoc full from a 2.81 to a 2.00 m median fit
    // of its training scans and 81 -> 83 % recall at (2 m, 5 deg) (ablation row 8); with the
    // descriptor noise below, 60 -> 120 took the fit 3.03 -> 2.27 m, the held-out median 0.74 ->
    // 0.60 m and recall 26/60/85 -> 41/68/86 % (row 10, bench/results/accuracy-ablations.md). final_div 25: annealing to 2e-5 measured 31 % against 28 % recall
    // (DESIGN.md section 3).
    c.stage2 = {120, 4, 5e-4, 1e-2, 1e-2, 0.3, 1.0, 25};
    c.aug_variants = 2;
    c.stage1_aug_variants = 3;  // 4 cached views per scan (the cost is one backbone pass each)
    // The reference's N(0, 0.1) on the unit descriptor instead of the shipped backbone profile's
    // 0.02: ReLoc full 1.56 -> 1.30 m mean, 83 -> 85 % recall at (2 m, 5 deg), LightLoc-style
    // 1.30 -> 1.33 m (ablation row 9): the regressor leans less on the global descriptor.
    c.global_noise = 0.1;
  } else if (profile == "tiny") {
    c.stage0 = {4, 4, 2e-4, 2e-3, 1e-2, 0.3, 1.0};
    c.stage1 = {40, 16, 5e-4, 5e-3, 1e-2, 0.3, 0.0};
    c.stage2 = {40, 8, 5e-4, 1e-2, 1e-2, 0.3, 1.0};  // 280 steps: the peak lr the paper's 25 epochs don't need
    c.aug_variants = 2;
    c.stage1_aug_variants = 1;
    c.clusters = 8;
  }
  return c;
}

std::string JobConfig::validate() const {
  if (stage != "0" && stage != "1" && stage != "2" && stage != "all")
    return "stage must be 0, 1, 2 or all (got '" + stage + "')";
  if (profile.empty()) return "profile is empty";
  if (!stage1_bundle.empty() && stage != "2")
    return "stage1_bundle names what a stage-2 job builds on (this job is stage '" + stage + "')";
  if (global_head != "reloc" && global_head != "lightloc")
    return "global_head must be reloc or lightloc (got '" + global_head + "')";
  if (device != "cpu" && device != "cuda") return "device must be cpu or cuda (got '" + device + "')";
  if (clusters < 2 || clusters > 100000) return "clusters must be in 2..100000";
  if (threads < 0 || threads > 1024) return "threads must be in 0..1024";
  if (!(voxel_size > 0.f) || voxel_size > 10.f) return "voxel_size must be in (0, 10]";
  if (scene_geometry != "fixed" && scene_geometry != "auto")
    return "scene_geometry must be fixed or auto (got '" + scene_geometry + "')";
  if (scan_step < 1) return "scan_step must be >= 1";
  if (max_scans < 0) return "max_scans must be >= 0";
  if (!(cache_mem_gb >= 0)) return "cache_mem_gb must be >= 0";
  if (aug_variants < 0 || aug_variants > 64) return "aug_variants must be in 0..64";
  if (stage1_aug_variants < 0 || stage1_aug_variants > 64) return "stage1_aug_variants must be in 0..64";
  if (!(stage0_segment_m >= 0 && stage0_segment_m <= 1e5)) return "stage0_segment_m must be in [0, 1e5]";
  if (samples_per_scan < 1) return "samples_per_scan must be >= 1";
  if (!(global_noise <= 10)) return "global_noise must be <= 10 (< 0 = the profile's value)";
  if (!(pose_beta >= 0) || !(barlow_weight >= 0) || !(barlow_lambda >= 0))
    return "pose_beta, barlow_weight and barlow_lambda must be >= 0";
  if (positives < 0 || positives > 16) return "positives must be in 0..16";
  if (!(label_smoothing >= 0 && label_smoothing < 1)) return "label_smoothing must be in [0, 1)";
  for (double p : {augment.p_yaw, augment.p_shift})
    if (!(p >= 0 && p <= 1)) return "augment probabilities must be in [0, 1]";
  if (!(augment.yaw_deg >= 0 && augment.yaw_deg <= 180) || !(augment.shift_m >= 0))
    return "augment.yaw_deg must be in [0, 180] and shift_m >= 0";
  using StageName = std::pair<const StageConfig*, const char*>;
  for (auto [s, n] : std::initializer_list<StageName>{{&stage0, "stage0"}, {&stage1, "stage1"}, {&stage2, "stage2"}}) {
    const std::string e = stage_problem(*s, n);
    if (!e.empty()) return e;
  }
  return "";
}

void apply_override(json& j, const std::string& a) {
  const auto eq = a.find('=');
  if (eq == std::string::npos || eq == 0)
    throw std::invalid_argument("override '" + a + "': expected key=value (e.g. stage2.epochs=5)");
  const std::string path = a.substr(0, eq), text = a.substr(eq + 1);
  json value;
  try {
    value = json::parse(text);
  } catch (const json::exception&) {
    value = text;  // bare words are strings: global_head=lightloc
  }
  json* node = &j;
  std::size_t start = 0;
  while (true) {
    const auto dot = path.find('.', start);
    const std::string key = path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (key.empty()) throw std::invalid_argument("override '" + a + "': empty key");
    if (dot == std::string::npos) {
      (*node)[key] = value;
      return;
    }
    json& child = (*node)[key];
    if (child.is_null()) child = json::object();
    if (!child.is_object()) throw std::invalid_argument("override '" + a + "': '" + key + "' is not an object");
    node = &child;
    start = dot + 1;
  }
}

JobConfig resolve_config(const std::string& profile, const std::string& config_file, const json& overrides) {
  json file = json::object();
  if (!config_file.empty()) {
    file = load_json_file(config_file);
    if (!file.is_object()) throw std::invalid_argument(config_file + ": expected a JSON object");
  }
  std::string prof = profile.empty() ? "cpu" : profile;
  if (file.contains("profile") && file["profile"].is_string()) prof = file["profile"].get<std::string>();
  if (overrides.contains("profile") && overrides["profile"].is_string()) prof = overrides["profile"].get<std::string>();
  json j = json::object();
  j["profile"] = prof;
  merge(j, file);
  merge(j, overrides);
  return JobConfig::from_json(j, config_file.empty() ? "config" : config_file);
}

}  // namespace reloc::trainer
