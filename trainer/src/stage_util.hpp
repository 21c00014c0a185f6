#pragma once
// Torch helpers shared by the stages: the one-cycle schedule, atomic checkpoints, the backbone
// feature cache, progress/cancel/NaN handling. Included only by trainer/src/stage*.cpp.
#include <torch/torch.h>

#include <chrono>
#include <fstream>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "data.hpp"
#include "reloc/io/log.hpp"
#include "reloc/io/progress.hpp"
#include "reloc/models/model_io.hpp"
#include "reloc/models/networks.hpp"
#include "reloc/trainer/job.hpp"

namespace reloc::trainer {

// One-cycle learning rate: cosine warm-up from lr_min to lr_max over the first `warmup` fraction
// of the steps, then cosine annealing to lr_min / final_div (torch's OneCycleLR with
// initial_lr = lr_min, min_lr = lr_min / final_div). torch 1.13 has no OneCycleLR in C++.
class OneCycleLR : public torch::optim::LRScheduler {
 public:
  OneCycleLR(torch::optim::Optimizer& opt, long total_steps, double lr_min, double lr_max, double warmup,
             double final_div = 1.0);
  OneCycleLR(torch::optim::Optimizer& opt, long total_steps, const StageConfig& s)
      : OneCycleLR(opt, total_steps, s.lr_min, s.lr_max, s.warmup, s.final_div) {}
  double lr_at(long step) const;
  long steps_done() const { return static_cast<long>(step_count_); }
  void restore(long steps_done);  // after a resume: jump to that step's lr

 protected:
  std::vector<double> get_lrs() override;

 private:
  torch::optim::Optimizer& opt_;
  long total_;
  double lo_, hi_, warm_, end_;
};

torch::Device job_device(const JobConfig& c);

// Deterministic per-epoch torch seed: the epoch's dropout/noise/sampling do not depend on whether
// the job was resumed before it.
void seed_epoch(const JobConfig& c, int stage, int epoch);

// Checkpoint = trainable module + optimizer + scheduler step + RNG state + epoch + the config it
// was written with. Written to path.tmp then renamed.
void save_checkpoint(const std::string& path, torch::nn::Module& net, torch::optim::Optimizer& opt,
                     const OneCycleLR& sched, int epoch, const nlohmann::json& fingerprint);
// Returns the epoch stored (0 when there is no checkpoint). Throws JobError if the checkpoint was
// written for a different config.
int load_checkpoint(const std::string& path, torch::nn::Module& net, torch::optim::Optimizer& opt, OneCycleLR& sched,
                    const nlohmann::json& fingerprint);
// The config fields that must match for a resume to be valid.
nlohmann::json fingerprint(const JobConfig& c, int stage);
// Only the weights of a checkpoint (for a warm restart); throws JobError when it does not fit `net`.
void load_checkpoint_weights(const std::string& path, torch::nn::Module& net);

// Backbone features (stride 8, [M, d] float CPU) + labels ([M, 3]) per entry, in memory up to a
// byte budget, then appended to a spill file on disk and read back on demand.
class FeatureStore {
 public:
  FeatureStore(std::string spill_path, std::size_t mem_budget_bytes);
  ~FeatureStore();
  std::size_t add(const torch::Tensor& feats, const torch::Tensor& labels);
  std::pair<torch::Tensor, torch::Tensor> get(std::size_t id) const;
  std::size_t size() const { return entries_.size(); }
  std::size_t bytes_in_memory() const { return mem_bytes_; }
  std::size_t bytes_on_disk() const { return disk_bytes_; }

 private:
  struct Entry {
    torch::Tensor feats, labels;  // undefined when on disk
    int64_t rows = 0, dim = 0, label_dim = 0;
    std::size_t offset = 0;  // into the spill file
  };
  std::string spill_path_;
  std::size_t budget_, mem_bytes_ = 0, disk_bytes_ = 0;
  std::vector<Entry> entries_;
  mutable std::fstream spill_;
  mutable std::mutex mu_;
};

// A batch of backbone-ready scans: voxel grids + labels concatenated.
struct InputBatch {
  std::vector<PreparedScan> scans;
  models::SparseTensor input(torch::Device dev) const;
  // [M, 6] float CPU (all scans, stride-8 row order): world label xyz, then the cell's mean
  // LiDAR-frame input point (the regressor's cell_xyz and the solver's source point).
  torch::Tensor labels() const;
};

// Runs the frozen backbone (no grad, fused CPU kernel) and splits the output per scan; checks the
// row counts against the labels. Returns (feats, labels) per scan, on the CPU.
std::vector<std::pair<torch::Tensor, torch::Tensor>> backbone_features(models::BackboneImpl& bb,
                                                                       const InputBatch& batch, torch::Device dev);

class StepReporter;

// Loads the backbone bundle for stages 1/2 and checks it matches the job's profile (JobError).
models::BackboneBundle open_backbone(const JobConfig& c, torch::Device dev);

// Runs the frozen backbone once over every scan of `set` voxelized at `voxel_size` (the scene's),
// `variants` times (variant 0 un-augmented when first_identity, the others with augmentation drawn
// from seed-derived generators) and stores the features; returns ids[scan][variant].
std::vector<std::vector<std::size_t>> cache_features(models::BackboneImpl& bb, const TrainSet& set,
                                                     const std::vector<std::size_t>& scans, const JobConfig& c,
                                                     float voxel_size, int variants, bool first_identity,
                                                     uint64_t stream, FeatureStore& store, StepReporter& rep,
                                                     torch::Device dev);

// Checks a scene name is usable as a file name.
std::string checked_scene_name(const JobConfig& c, const TrainSet& set);

// Progress bar + hook + cancel + NaN check + ETA for one stage's training loop.
class StepReporter {
 public:
  StepReporter(const JobHooks& hooks, const JobConfig& c, std::string stage, int epochs, long steps_per_epoch);
  void begin_epoch(int epoch);
  // Throws JobCancelled when cancel is set, std::runtime_error for a non-finite loss.
  void step(long step, double loss);
  void end_epoch();
  void phase(const std::string& name, long done, long total);  // non-training work (features)
  double epoch_mean() const { return n_ ? sum_ / n_ : 0.0; }

 private:
  const JobHooks& hooks_;
  std::string stage_;
  int epochs_, epoch_ = 0;
  long steps_;
  bool bar_enabled_;
  std::unique_ptr<ProgressBar> bar_;
  double sum_ = 0;
  long n_ = 0, done_steps_ = 0;
  std::chrono::steady_clock::time_point start_;
};

// A model version string from the UTC time (the manifests' date: reloc::utc_now_iso, io/log.hpp).
std::string make_version();

// Copies every parameter and buffer of src into the same-named one of dst (same shapes).
void copy_state(torch::nn::Module& src, torch::nn::Module& dst);

}  // namespace reloc::trainer
