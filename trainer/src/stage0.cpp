// Stage 0: pre-train the scene-agnostic backbone by scene coordinate regression over several
// datasets (scenes), each with its own throw-away regressor head on the local features.
#include <algorithm>
#include <cmath>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <numeric>

#include <spdlog/spdlog.h>

#include "probe.hpp"
#include "reloc/models/model_io.hpp"
#include "stage_runner.hpp"
#include "stage_util.hpp"
#include "stages.hpp"

namespace reloc::trainer {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// Backbone + one head per pre-training scene: the unit the optimizer and checkpoints see.
struct Stage0NetImpl : torch::nn::Module {
  Stage0NetImpl(const models::Profile& p, int scenes) {
    backbone = register_module("backbone", models::Backbone(p));
    heads = register_module("heads", torch::nn::ModuleList());
    const int c = p.regressor_width > 0 ? p.regressor_width : p.d;
    for (int i = 0; i < scenes; ++i) heads->push_back(models::Regressor(p.d, c, p.regressor_blocks, p.block_form));
  }
  models::Backbone backbone{nullptr};
  torch::nn::ModuleList heads{nullptr};
};
TORCH_MODULE(Stage0Net);

}  // namespace

StageOutput run_stage0(const JobConfig& c, const JobHooks& hooks) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto& sc = c.stage0;
  const std::vector<std::string>& roots = c.stage == Stage::kAll ? c.backbone_datasets : c.datasets;
  if (roots.empty())
    throw JobError(c.stage == Stage::kAll ? "stage all: stage 0 needs --backbone-dataset DIR (scenes other than "
                                            "the one being trained)"
                                          : "stage 0: no --dataset given");
  std::vector<TrainSet> sets;
  for (const auto& r : roots) sets.push_back(load_train_set(r, c.scan_step, c.max_scans));
  if (c.stage == Stage::kAll) {
    // Never pre-train on the scene the model is evaluated on.
    for (const auto& r : roots)
      for (const auto& d : c.datasets)
        if (fs::exists(r) && fs::exists(d) && fs::equivalent(r, d))
          throw JobError("stage 0 must not pre-train on the scene being trained ('" + d + "')");
  }
  models::Profile p;
  try {
    p = models::Profile::builtin(c.profile);
  } catch (const std::exception& e) {
    throw JobError(e.what());
  }
  const torch::Device dev = job_device(c);
  torch::manual_seed(c.seed);
  // One throw-away head per segment of every scene; a head regresses its cells relative to its
  // segment's centre, in units of their RMS (as stage 2 sets the regressor's output unit: unit-scale
  // outputs took hundreds of steps just to reach a town's tens of metres).
  std::vector<Segments> segs;
  std::vector<int> head_base;
  int heads = 0;
  for (std::size_t s = 0; s < sets.size(); ++s) {
    segs.push_back(segment_scans(sets[s], c.stage0_segment_m, c.seed + s));
    head_base.push_back(heads);
    heads += static_cast<int>(segs.back().centre.size());
  }
  auto head_of = [&](int s, int i) { return head_base[s] + segs[s].of_scan[static_cast<std::size_t>(i)]; };
  auto centre_of = [&](int s, int i) {  // segment centre, in the scene's label frame (minus coord_mean)
    return (segs[s].centre[static_cast<std::size_t>(segs[s].of_scan[static_cast<std::size_t>(i)])] - sets[s].coord_mean)
        .cast<float>()
        .eval();
  };
  spdlog::info("stage 0: {} scenes, {} segment heads (segment_m {})", sets.size(), heads, c.stage0_segment_m);
  Stage0Net net(p, heads);
  {
    torch::NoGradGuard ng;
    std::vector<double> sq(static_cast<std::size_t>(heads), 0.0), rows(static_cast<std::size_t>(heads), 0.0);
    std::vector<int> seen(static_cast<std::size_t>(heads), 0);
    for (std::size_t s = 0; s < sets.size(); ++s)
      for (std::size_t i = 0; i < sets[s].scans.size(); i += 7) {  // a few scans per head suffice
        const auto h = static_cast<std::size_t>(head_of(int(s), int(i)));
        if (seen[h]++ >= 2) continue;
        const Eigen::Vector3f ctr = centre_of(int(s), int(i));
        for (const auto& l : prepare_scan(sets[s].cloud(i), sets[s].scans[i].T_world_lidar, sets[s].coord_mean,
                                          c.voxel_size, Augmentation{})
                                 .labels)
          sq[h] += (l - ctr).cast<double>().squaredNorm(), rows[h] += 3;
      }
    for (int h = 0; h < heads; ++h)
      net->heads[h]->as<models::RegressorImpl>()->out_scale.fill_(
          std::max(1.0, std::sqrt(sq[static_cast<std::size_t>(h)] / std::max(1.0, rows[static_cast<std::size_t>(h)]))));
  }
  if (!c.stage0_init.empty()) {
    load_checkpoint_weights(c.stage0_init, *net);
    spdlog::info("stage 0: starting from the weights in {}", c.stage0_init);
  }
  net->to(dev);

  // (scene, scan) pairs, shuffled per epoch from a seed-derived generator.
  std::vector<std::pair<int, int>> items;
  for (std::size_t s = 0; s < sets.size(); ++s)
    for (std::size_t i = 0; i < sets[s].scans.size(); ++i) items.emplace_back(int(s), int(i));
  const long steps = std::max<long>(1, static_cast<long>(items.size()) / sc.batch);
  StageRunner runner(0, c, hooks, *net, net->parameters(), steps, {"loss"}, t0);
  const int done = runner.resume();
  // Per-epoch probe on a held-out scene (never one the heads train on).
  std::unique_ptr<FeatureProbe> probe;
  json probes = json::array();
  if (!c.probe_dataset.empty()) {
    for (const auto& r : roots)
      if (fs::exists(r) && fs::exists(c.probe_dataset) && fs::equivalent(r, c.probe_dataset))
        throw JobError("stage 0: the probe dataset must be held out ('" + r + "' is trained on)");
    probe = std::make_unique<FeatureProbe>(c.probe_dataset, c.voxel_size);
  }
  auto run_probe = [&](int epoch) {
    if (!probe) return;
    json r = probe->measure(*net->backbone, dev);
    r["epoch"] = epoch;
    spdlog::info(
        "stage 0: epoch {} probe (held-out scene, nearest feature across drives): median {:.2f} m, "
        "{:.1f} % within 2 m (constant predictor {:.2f} m)",
        epoch, r["probe_median_m"].get<double>(), 100.0 * r["probe_within_2m"].get<double>(),
        r["constant_median_m"].get<double>());
    std::ofstream((fs::path(c.out) / "stage0_probe.jsonl").string(), std::ios::app) << r.dump() << "\n";
    probes.push_back(r);
  };
  if (done == 0) run_probe(0);
  std::vector<std::pair<int, int>> order;
  EpochHooks epoch;
  epoch.begin = [&](int, std::mt19937_64& rng) {
    net->train();
    order = items;
    std::shuffle(order.begin(), order.end(), rng);
  };
  epoch.step = [&](long s, std::mt19937_64& rng) {
    InputBatch batch;
    std::vector<int> head_idx;
    std::vector<Eigen::Vector3f> centre;
    for (int k = 0; k < sc.batch; ++k) {
      const auto [si, i] = order[static_cast<std::size_t>(s * sc.batch + k)];
      const TrainSet& set = sets[si];
      // Stage 0 trains the backbone, so augmentation is sampled fresh for every scan.
      batch.scans.push_back(prepare_scan(set.cloud(i), set.scans[i].T_world_lidar, set.coord_mean, c.voxel_size,
                                         sample_augmentation(c.augment, rng)));
      head_idx.push_back(head_of(si, i));
      centre.push_back(centre_of(si, i));
    }
    const models::SparseTensor f = net->backbone->forward(batch.input(dev));
    const auto off = f.offsets();
    std::vector<torch::Tensor> preds, targets;
    const torch::Tensor labels = batch.labels().narrow(1, 0, 3);
    for (std::size_t b = 0; b < batch.scans.size(); ++b) {
      const auto head = net->heads[head_idx[b]]->as<models::RegressorImpl>();
      preds.push_back(head->forward(f.feats.narrow(0, off[b], off[b + 1] - off[b])));
      const torch::Tensor ctr = torch::tensor({centre[b].x(), centre[b].y(), centre[b].z()});
      targets.push_back(labels.narrow(0, off[b], off[b + 1] - off[b]) - ctr);
    }
    return StepLoss{torch::nn::functional::l1_loss(torch::cat(preds, 0), torch::cat(targets, 0).to(dev)), {}};
  };
  epoch.end = run_probe;
  runner.train(epoch);

  StageOutput out;
  out.path = backbone_path(c);
  out.version = make_version();
  out.losses = {{"l1", runner.last_epoch_means().at(0)}};
  models::BundleManifest m;
  m.kind = "backbone";
  m.version = out.version;
  m.profile = p;
  m.voxel_size = c.voxel_size;
  json data = json::array();
  for (const auto& s : sets) data.push_back(s.summary());
  m.training = {{"stage", 0},
                {"method", "SCR pre-training with a throw-away regressor head per segment of each scene"},
                {"segment_heads", heads},
                {"datasets", data},
                {"config", c.to_json()},
                {"finished", utc_now_iso()},
                {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()},
                {"final_losses", out.losses}};
  if (probe) m.training["probe"] = {{"dataset", c.probe_dataset}, {"epochs", probes}};
  net->backbone->to(torch::kCPU);
  models::save_module(out.path, *net->backbone, m);
  spdlog::info("stage 0: backbone written to {}", out.path);
  return out;
}

}  // namespace reloc::trainer
