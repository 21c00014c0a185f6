#include "reloc/trainer/job_config.hpp"

#include <stdexcept>

#include "reloc/io/config.hpp"

namespace reloc::trainer {

using nlohmann::json;

namespace {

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

json JobConfig::to_json() const { return fields_to_json(*this); }

JobConfig JobConfig::from_json(const json& j, const std::string& ctx) {
  if (!j.is_object()) throw std::invalid_argument(ctx + ": expected a JSON object");
  const auto profile = j.find("profile");
  // Nested objects merge over the profile's defaults, so {"stage1": {"epochs": 3}} keeps the rest.
  JobConfig c = defaults(profile != j.end() && profile->is_string() ? profile->get<std::string>() : "cpu");
  fields_from_json(j, c, ctx);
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
    // The LFE attends over 512 random cells of each training scan instead of all (~2,000): stage 2
    // of ReLoc full 45.5 -> 24.5 s per epoch on the full bench, held out within noise (40 epochs:
    // 2.26 -> 2.16 m mean, 1.10 -> 1.09 m median, 80 -> 80 % at (2 m, 5 deg); ablation row 17).
    c.lfe_context_cells = 512;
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
  if (profile.empty()) return "profile is empty";
  const std::string range = fields_problem(*this);
  if (!range.empty()) return range;
  if (!stage1_bundle.empty() && stage != Stage::k2)
    return "stage1_bundle names what a stage-2 job builds on (this job is stage '" + std::string(enum_name(stage)) +
           "')";
  if (!coord_prior.empty() && coord_prior != "none" && coord_prior != "pose_head")
    return "coord_prior must be '', 'none' or 'pose_head' (got '" + coord_prior + "')";
  if (coord_prior == "pose_head" && global_head != GlobalHead::kReloc)
    return "coord_prior 'pose_head' needs the ReLoc global head (the pose head is part of it)";
  using StageName = std::pair<const StageConfig*, const char*>;
  for (auto [s, n] : std::initializer_list<StageName>{{&stage0, "stage0"}, {&stage1, "stage1"}, {&stage2, "stage2"}})
    if (!(s->lr_max >= s->lr_min)) return std::string(n) + ": need 0 < lr_min <= lr_max";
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
