#pragma once
// The loop every training stage runs; stages 0, 1 and 2 plug into it. It owns what they share:
// AdamW with the one-cycle schedule, the resume from the stage's checkpoint, a seed and a shuffle
// generator per epoch (so a resumed job draws what an uninterrupted one would), the gradient step
// with clipping, progress, cancel and the NaN check, the CSV log, and a checkpoint after every
// epoch. A stage supplies what differs: its module and trainable parameters, one step's loss, and
// what happens when an epoch begins and ends. Included only by trainer/src/stage*.cpp.
#include <chrono>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "stage_util.hpp"
#include "train_log.hpp"

namespace reloc::trainer {

// One optimisation step's loss and the components the log keeps (the total first; empty: the
// total alone).
struct StepLoss {
  torch::Tensor loss;
  std::vector<double> parts;
};

struct EpochHooks {
  // Before the epoch's steps: training mode, the epoch's shuffle from `rng`.
  std::function<void(int epoch, std::mt19937_64& rng)> begin;
  // One step's loss; `rng` is the epoch's generator, after begin drew from it.
  std::function<StepLoss(long step, std::mt19937_64& rng)> step;
  // After the epoch's checkpoint (optional).
  std::function<void(int epoch)> end;
};

class StageRunner {
 public:
  // stage: 0, 1 or 2 (config block, checkpoint, log and seeds follow it); net: what the checkpoint
  // holds; params: what the optimizer trains and clips; log_columns: the loss components' names.
  StageRunner(int stage, const JobConfig& c, const JobHooks& hooks, torch::nn::Module& net,
              std::vector<torch::Tensor> params, long steps_per_epoch, std::vector<std::string> log_columns,
              std::chrono::steady_clock::time_point t0);

  // Progress and cancel for the work before training (the feature cache).
  StepReporter& reporter() { return rep_; }
  // Loads the stage's checkpoint when the job resumes and opens the log; returns the epochs
  // already done (0: a fresh start). Call it once, after anything that must run on the fresh
  // weights (the initial evaluation), before train.
  int resume();
  void train(const EpochHooks& hooks);
  std::vector<double> last_epoch_means() const { return log_->last_epoch_means(); }

 private:
  int stage_;
  const JobConfig& c_;
  const StageConfig& sc_;
  torch::nn::Module& net_;
  std::vector<torch::Tensor> params_;
  long steps_;
  std::vector<std::string> columns_;
  std::chrono::steady_clock::time_point t0_;
  torch::optim::AdamW opt_;
  OneCycleLR sched_;
  StepReporter rep_;
  std::string checkpoint_;
  nlohmann::json fingerprint_;
  std::unique_ptr<TrainLog> log_;
  int done_ = 0;
};

}  // namespace reloc::trainer
