#pragma once
// The three training stages (torch inside, torch-free interface).
#include <nlohmann/json.hpp>
#include <string>

#include "reloc/trainer/job.hpp"

namespace reloc::trainer {

struct StageOutput {
  std::string path;  // the bundle written
  std::string scene, version;
  nlohmann::json losses = nlohmann::json::object();  // last epoch's mean loss components
  nlohmann::json metrics = nlohmann::json::object();  // training-data errors at init and at the end
};

// Paths every stage agrees on.
std::string backbone_path(const JobConfig& c);  // c.backbone or OUT/backbone.safetensors
std::string stage1_path(const JobConfig& c, const std::string& scene);  // OUT/<scene>.stage1.safetensors
std::string scene_path(const JobConfig& c, const std::string& scene);  // OUT/<scene>.safetensors
std::string checkpoint_path(const JobConfig& c, int stage);  // OUT/checkpoints/stageN.pt

// Sets torch's intra/inter-op threads and validates the device; throws JobError.
void setup_runtime(const JobConfig& c);

StageOutput run_stage0(const JobConfig& c, const JobHooks& hooks);
StageOutput run_stage1(const JobConfig& c, const JobHooks& hooks);
StageOutput run_stage2(const JobConfig& c, const JobHooks& hooks);

}  // namespace reloc::trainer
