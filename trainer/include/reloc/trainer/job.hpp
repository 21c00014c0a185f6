#pragma once
// Running a training job (stage 0, 1, 2 or all) in-process. Torch-free interface: the CLI and the
// DDS service front include only this; the stages live in trainer/src/*.cpp.
#include <atomic>
#include <functional>
#include <stdexcept>
#include <string>

#include "reloc/trainer/job_config.hpp"

namespace reloc::trainer {

// Thrown when a cancel was observed (checked at every optimisation step).
class JobCancelled : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Bad input (missing dataset, invalid config): the job never started training.
class JobError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Progress {
  std::string stage;  // "0", "1", "2"
  std::string phase;  // "features", "train", "export"
  int epoch = 0, epochs = 0;  // epoch is 1-based while training
  long step = 0, steps = 0;  // within the epoch
  double loss = 0;  // running mean of the epoch so far
  double eta_s = 0;  // whole stage remaining
};

struct JobHooks {
  std::function<void(const Progress&)> on_progress;  // called often; keep it cheap
  const std::atomic<bool>* cancel = nullptr;  // set -> JobCancelled at the next step
};

struct JobResult {
  std::string backbone_path;  // the backbone used / produced
  std::string scene_path;  // stage 2 (or stage 1 when it is the last stage): the scene bundle
  std::string stage1_path;  // stage 1 ran: its bundle (what a later stage-2 job builds on)
  std::string scene;
  std::string version;
  nlohmann::json final_losses = nlohmann::json::object();
  double seconds = 0;
};

// Runs the stages the config asks for. Throws JobError (bad input), JobCancelled, or
// std::runtime_error (e.g. "stage 1: loss is NaN at epoch 3 step 7").
JobResult run_job(const JobConfig& config, const JobHooks& hooks = {});

}  // namespace reloc::trainer
