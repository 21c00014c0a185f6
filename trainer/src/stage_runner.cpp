#include "stage_runner.hpp"

#include <filesystem>

#include <spdlog/spdlog.h>

#include "stages.hpp"

namespace reloc::trainer {

namespace fs = std::filesystem;

namespace {

const StageConfig& stage_config(const JobConfig& c, int stage) {
  return stage == 0 ? c.stage0 : stage == 1 ? c.stage1 : c.stage2;
}

}  // namespace

StageRunner::StageRunner(int stage, const JobConfig& c, const JobHooks& hooks, torch::nn::Module& net,
                         std::vector<torch::Tensor> params, long steps_per_epoch, std::vector<std::string> log_columns,
                         std::chrono::steady_clock::time_point t0)
    : stage_(stage),
      c_(c),
      sc_(stage_config(c, stage)),
      net_(net),
      params_(std::move(params)),
      steps_(steps_per_epoch),
      columns_(std::move(log_columns)),
      t0_(t0),
      opt_(params_, torch::optim::AdamWOptions(sc_.lr_max).weight_decay(sc_.weight_decay)),
      sched_(opt_, steps_per_epoch * sc_.epochs, sc_),
      rep_(hooks, c, std::to_string(stage), sc_.epochs, steps_per_epoch),
      checkpoint_(checkpoint_path(c, stage)),
      fingerprint_(fingerprint(c, stage)) {}

int StageRunner::resume() {
  done_ = c_.resume ? load_checkpoint(checkpoint_, net_, opt_, sched_, fingerprint_) : 0;
  if (done_) spdlog::info("stage {}: resuming after epoch {} from {}", stage_, done_, checkpoint_);
  fs::create_directories(c_.out);
  log_ = std::make_unique<TrainLog>((fs::path(c_.out) / ("stage" + std::to_string(stage_) + "_log.csv")).string(),
                                    columns_, done_);
  return done_;
}

void StageRunner::train(const EpochHooks& hooks) {
  if (!log_) resume();
  for (int epoch = done_ + 1; epoch <= sc_.epochs; ++epoch) {
    seed_epoch(c_, stage_, epoch);
    auto rng = make_rng(c_.seed, 10 * static_cast<uint64_t>(stage_), static_cast<uint64_t>(epoch));
    hooks.begin(epoch, rng);
    rep_.begin_epoch(epoch);
    for (long s = 0; s < steps_; ++s) {
      StepLoss r = hooks.step(s, rng);
      if (r.parts.empty()) r.parts = {r.loss.item<double>()};
      opt_.zero_grad();
      r.loss.backward();
      if (sc_.grad_clip > 0) torch::nn::utils::clip_grad_norm_(params_, sc_.grad_clip);
      const double lr = sched_.lr_at(sched_.steps_done());
      opt_.step();
      sched_.step();
      rep_.step(s, r.parts[0]);
      log_->add(epoch, s, r.parts, lr, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count());
    }
    rep_.end_epoch();
    log_->flush();
    save_checkpoint(checkpoint_, net_, opt_, sched_, epoch, fingerprint_);
    if (hooks.end) hooks.end(epoch);
  }
}

}  // namespace reloc::trainer
