// Stage 2 (backbone + stage 1 frozen): LFE + regressor on world-coordinate labels, 256 voxels
// sampled per scan after the LFE, L1, one-cycle AdamW, grad clip, augmentation; exports the scene
// bundle the Localizer loads.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>

#include <spdlog/spdlog.h>

#include "reloc/io/sha256.hpp"
#include "stage_runner.hpp"
#include "stage_util.hpp"
#include "stages.hpp"

namespace reloc::trainer {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

struct Batch {
  torch::Tensor feats, labels, cell_xyz;  // labels: world - coord_mean; cell_xyz: LiDAR frame
  models::Offsets off;
};

Batch cat_entries(const std::vector<std::pair<torch::Tensor, torch::Tensor>>& e, torch::Device dev) {
  Batch b;
  std::vector<torch::Tensor> f, l;
  b.off.push_back(0);
  for (const auto& [fe, la] : e) {
    f.push_back(fe);
    l.push_back(la);
    b.off.push_back(b.off.back() + fe.size(0));
  }
  b.feats = torch::cat(f, 0).to(dev);
  const torch::Tensor t = torch::cat(l, 0).to(dev);  // [N, 6], see InputBatch::labels
  b.labels = t.narrow(1, 0, 3);
  b.cell_xyz = t.narrow(1, 3, 3);
  return b;
}

// The stage-1 bundle this job builds on (c.stage1_bundle, else OUT/<scene>.stage1.safetensors),
// checked to be stage 1 of this scene, profile and backbone; JobError with the reason otherwise.
models::SceneBundle open_stage1(const JobConfig& c, const std::string& scene, const models::BundleManifest& bb,
                                const std::string& bb_sha256, torch::Device dev) {
  const bool named = !c.stage1_bundle.empty();
  const std::string s1 = named ? c.stage1_bundle : stage1_path(c, scene);
  if (!fs::is_regular_file(s1))
    throw JobError("stage 2 needs the stage-1 bundle '" + s1 + "'" +
                   (named ? std::string(": stage1_bundle does not exist")
                          : std::string(" (run --stage 1 first with this --out, or name the one to build on: "
                                        "--stage1-bundle PATH, or `submit --from-job ID`)")));
  models::SceneBundle prev;
  try {
    const models::BundleManifest m = models::read_manifest(s1);
    const json stage = m.training.is_object() ? m.training.value("stage", json()) : json();
    if (m.kind != "scene" || stage != 1)
      throw JobError("'" + s1 + "' is not a stage-1 bundle (kind '" + m.kind + "', training.stage " + stage.dump() +
                     ")");
    if (m.scene != scene)
      throw JobError("stage-1 bundle '" + s1 + "' is scene '" + m.scene + "', this job trains '" + scene + "'");
    if (m.profile.name != bb.profile.name)
      throw JobError("stage-1 bundle '" + s1 + "' is profile '" + m.profile.name + "', the backbone's is '" +
                     bb.profile.name + "'");
    if (!m.backbone_sha256.empty() && m.backbone_sha256 != bb_sha256)
      throw JobError("stage-1 bundle '" + s1 + "' was trained against backbone sha256 " +
                     short_hash(m.backbone_sha256) + ", this job's backbone '" + backbone_path(c) + "' is " +
                     short_hash(bb_sha256));
    prev = models::load_scene(s1, bb, dev);
  } catch (const JobError&) {
    throw;
  } catch (const std::exception& e) {
    throw JobError(e.what());
  }
  spdlog::info("stage 2: builds on the stage-1 bundle {} (version {})", s1, prev.manifest.version);
  return prev;
}

}  // namespace

StageOutput run_stage2(const JobConfig& c, const JobHooks& hooks) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto& sc = c.stage2;
  if (c.datasets.size() != 1) throw JobError("stage 2 trains one scene: give exactly one --dataset");
  const TrainSet set = load_train_set(c.datasets[0], c.scan_step, c.max_scans);
  const std::string scene_name = checked_scene_name(c, set);
  const int n = static_cast<int>(set.scans.size());
  const torch::Device dev = job_device(c);
  models::BackboneBundle bb = open_backbone(c, dev);
  // The scene head's sizes: the backbone's profile, with the job's regressor width if it names one.
  models::Profile p = bb.manifest.profile;
  if (c.regressor_width > 0) p.regressor_width = c.regressor_width;
  if (!c.coord_prior.empty()) p.coord_prior = c.coord_prior;
  if (const std::string err = p.validate(); !err.empty()) throw JobError("stage 2: scene profile: " + err);

  const std::string bb_sha256 = sha256_file_hex(backbone_path(c));
  models::SceneBundle prev = open_stage1(c, scene_name, bb.manifest, bb_sha256, dev);
  if ((prev.manifest.coord_mean - set.coord_mean).norm() > 1e-3)
    throw JobError("stage 2: the training scans differ from stage 1's (coordinate mean moved by " +
                   std::to_string((prev.manifest.coord_mean - set.coord_mean).norm()) + " m)");
  // Stage 1 chose the scene's voxel size (and thresholds, carried over in the manifest): train on
  // the same grid rather than choosing again.
  const float voxel = prev.manifest.voxel_size;
  if (c.scene_geometry == SceneGeometryMode::kFixed && voxel != c.voxel_size)
    spdlog::warn(
        "stage 2: the stage-1 bundle uses voxel {} m, not the job's {} m (scene_geometry auto "
        "in stage 1?): keeping stage 1's",
        voxel, c.voxel_size);
  spdlog::info("stage 2: scene voxel {:.3f} m (from stage 1)", voxel);

  // Fresh LFE/regressor (--no-lfe drops the LFE); the stage-1 head is copied in and frozen.
  torch::manual_seed(c.seed + 2);
  const std::string head = prev.manifest.global_head;
  models::SceneModel scene(p, head, c.lfe, prev.manifest.num_clusters);
  scene->to(dev);
  if (head == "lightloc") {
    copy_state(*prev.net->lightloc, *scene->lightloc);
  } else {
    copy_state(*prev.net->global, *scene->global);
    copy_state(*prev.net->pose, *scene->pose);
    copy_state(*prev.net->proj, *scene->proj);
  }
  std::vector<torch::Tensor> params;
  for (auto& prm : scene->parameters()) prm.set_requires_grad(false);
  std::vector<torch::nn::Module*> trainable{scene->regressor.get()};
  if (c.lfe) trainable.push_back(scene->lfe.get());
  for (auto* m : trainable)
    for (auto& prm : m->parameters()) {
      prm.set_requires_grad(true);
      params.push_back(prm);
    }
  auto set_train = [&](bool on) {
    scene->eval();  // frozen stage-1 modules stay in eval mode (BatchNorm statistics, dropout)
    if (on)
      for (auto* m : trainable) m->train();
  };

  const int per_step = std::min(n, sc.batch);
  const long steps = std::max(1, n / per_step);
  StageRunner runner(2, c, hooks, *scene, params, steps, {"loss"}, t0);
  StepReporter& rep = runner.reporter();

  // Cache: K augmented variants per scan (each epoch draws one), plus un-augmented features of up
  // to 64 evenly spread scans for the training-data error. K = 0: recompute every batch.
  FeatureStore store((fs::path(c.out) / "cache" / "stage2_features.bin").string(),
                     static_cast<std::size_t>(c.cache_mem_gb * (1ull << 30)));
  std::vector<std::size_t> all(static_cast<std::size_t>(n)), eval_scans;
  for (int i = 0; i < n; ++i) all[static_cast<std::size_t>(i)] = static_cast<std::size_t>(i);
  for (int k = 0; k < std::min(n, 64); ++k)
    eval_scans.push_back(static_cast<std::size_t>(k) * static_cast<std::size_t>(n) / std::min(n, 64));
  const int variants = c.aug_variants;
  const auto ids = variants > 0 ? cache_features(*bb.net, set, all, c, voxel, variants, false, 2, store, rep, dev)
                                : std::vector<std::vector<std::size_t>>();
  const auto eval_ids = cache_features(*bb.net, set, eval_scans, c, voxel, 1, true, 3, store, rep, dev);
  spdlog::info("stage 2: features cached ({} variants x {} scans + {} eval scans; {} MiB in memory, {} MiB on disk)",
               variants, n, eval_scans.size(), store.bytes_in_memory() >> 20, store.bytes_on_disk() >> 20);

  auto evaluate = [&]() {
    torch::NoGradGuard ng;
    set_train(false);
    std::vector<float> errs;
    for (std::size_t i0 = 0; i0 < eval_ids.size(); i0 += 8) {
      std::vector<std::pair<torch::Tensor, torch::Tensor>> e;
      for (std::size_t i = i0; i < std::min(eval_ids.size(), i0 + 8); ++i) e.push_back(store.get(eval_ids[i][0]));
      const Batch b = cat_entries(e, dev);
      const torch::Tensor err = (scene->forward(b.feats, b.off, b.cell_xyz, 0.0) - b.labels)
                                    .pow(2)
                                    .sum(1)
                                    .sqrt()
                                    .to(torch::kCPU)
                                    .contiguous();
      errs.insert(errs.end(), err.data_ptr<float>(), err.data_ptr<float>() + err.numel());
    }
    std::vector<double> d(errs.begin(), errs.end());
    double mean = 0;
    for (double v : d) mean += v;
    return json{{"mean_coord_err_m", mean / std::max<std::size_t>(1, d.size())}, {"median_coord_err_m", median(d)}};
  };
  {
    // Output unit = the labels' RMS coordinate (see RegressorImpl::out_scale), from the eval scans.
    // With a coordinate prior the output is the offset from it: its unit is the offsets' RMS, and
    // the labels' RMS becomes the unit of the cell_xyz input.
    torch::NoGradGuard ng;
    set_train(false);
    double sq = 0, sq_off = 0, rows = 0;
    for (const auto& id : eval_ids) {
      const auto [f, t] = store.get(id[0]);
      const torch::Tensor l = t.narrow(1, 0, 3);
      sq += l.pow(2).sum().item<double>();
      rows += static_cast<double>(l.numel());
      if (scene->xyz_scale.defined()) {
        const models::Offsets one{0, f.size(0)};
        const torch::Tensor xyz = t.narrow(1, 3, 3).to(dev);
        const torch::Tensor prior = scene->coord_prior(scene->descriptor(f.to(dev), one), one, xyz);
        sq_off += (l.to(dev) - prior).pow(2).sum().item<double>();
      }
    }
    const double label_rms = std::max(1.0, std::sqrt(sq / std::max(1.0, rows)));
    if (scene->xyz_scale.defined()) {
      scene->xyz_scale.fill_(label_rms);
      const double offset_rms = std::max(0.1, std::sqrt(sq_off / std::max(1.0, rows)));
      scene->regressor->out_scale.fill_(offset_rms);
      spdlog::info("stage 2: coordinate prior from the stage-1 pose head: offsets' RMS {:.3g} m (labels' {:.3g} m)",
                   offset_rms, label_rms);
    } else {
      scene->regressor->out_scale.fill_(label_rms);
    }
    if (scene->lfe && c.lfe_feature_scale) {
      // The local features' RMS norm: the LFE's step is beta times this (see LfeImpl).
      double fsq = 0, frows = 0;
      for (const auto& id : eval_ids) {
        const torch::Tensor f = store.get(id[0]).first;
        fsq += f.pow(2).sum().item<double>();
        frows += static_cast<double>(f.size(0));
      }
      const double rms = std::sqrt(fsq / std::max(1.0, frows));
      scene->lfe->feature_scale.fill_(rms > 0 ? rms : 1.0);
      spdlog::info("stage 2: local feature RMS norm {:.3g} (LFE step = beta x this)", rms);
    }
  }
  StageOutput out;
  out.metrics["init"] = evaluate();

  // The reference's N(0, 0.1) on the unit descriptor; the cpu profile's 0.02 unless the job says.
  const double global_noise = c.global_noise >= 0 ? c.global_noise : static_cast<double>(p.global_noise);
  runner.resume();
  std::vector<std::size_t> order;
  EpochHooks epoch;
  epoch.begin = [&](int, std::mt19937_64& rng) {
    set_train(true);
    order = all;
    std::shuffle(order.begin(), order.end(), rng);
  };
  epoch.step = [&](long s, std::mt19937_64& rng) {
    std::vector<std::pair<torch::Tensor, torch::Tensor>> e;
    if (variants > 0) {
      for (int k = 0; k < per_step; ++k)
        e.push_back(store.get(ids[order[static_cast<std::size_t>(s * per_step + k)]][rng() % variants]));
    } else {
      InputBatch in;
      for (int k = 0; k < per_step; ++k) {
        const std::size_t i = order[static_cast<std::size_t>(s * per_step + k)];
        in.scans.push_back(prepare_scan(set.cloud(i), set.scans[i].T_world_lidar, set.coord_mean, voxel,
                                        sample_augmentation(c.augment, rng)));
      }
      e = backbone_features(*bb.net, in, dev);
    }
    const Batch b = cat_entries(e, dev);
    torch::Tensor g;
    {
      torch::NoGradGuard ng;
      g = scene->descriptor(b.feats, b.off);
    }
    // Sample voxels per scan; the LFE computes only those rows, with keys and values from the
    // whole scan (or from lfe_context_cells random cells of it, the sampled ones among them).
    std::vector<torch::Tensor> pick, pick_global, context;
    models::Offsets soff{0}, coff{0};
    for (std::size_t k = 0; k + 1 < b.off.size(); ++k) {
      const int64_t rows = b.off[k + 1] - b.off[k];
      const int64_t take = std::min<int64_t>(rows, c.samples_per_scan);
      const torch::Tensor perm = torch::randperm(rows, torch::kInt64);
      const int64_t ctx =
          c.lfe && c.lfe_context_cells > 0 ? std::clamp<int64_t>(c.lfe_context_cells, take, rows) : rows;
      if (ctx < rows) {  // the first `take` of the context are the sampled rows
        context.push_back(perm.narrow(0, 0, ctx) + b.off[k]);
        coff.push_back(coff.back() + ctx);
        pick.push_back(torch::arange(take, torch::kInt64));
      } else {
        context.push_back(torch::arange(b.off[k], b.off[k + 1], torch::kInt64));
        coff.push_back(coff.back() + rows);
        pick.push_back(perm.narrow(0, 0, take));
      }
      pick_global.push_back(context.back().index_select(0, pick.back()));
      soff.push_back(soff.back() + take);
    }
    const torch::Tensor sel = torch::cat(pick_global).to(dev);
    const bool subset = coff.back() < b.off.back();
    const torch::Tensor local = subset ? scene->local(b.feats.index_select(0, torch::cat(context).to(dev)), coff, pick)
                                       : scene->local(b.feats, b.off, pick);
    const torch::Tensor pred = scene->regress(g, local, soff, b.cell_xyz.index_select(0, sel), global_noise);
    return StepLoss{torch::nn::functional::l1_loss(pred, b.labels.index_select(0, sel)), {}};
  };
  runner.train(epoch);
  out.metrics["final"] = evaluate();
  out.losses = {{"l1", runner.last_epoch_means().at(0)}};
  spdlog::info("stage 2: training-data {} -> {}", out.metrics["init"].dump(), out.metrics["final"].dump());

  out.scene = scene_name;
  out.version = make_version();
  out.path = scene_path(c, scene_name);
  models::BundleManifest m = prev.manifest;
  m.profile = p;
  m.version = out.version;
  m.lfe = c.lfe;
  m.backbone_sha256 = bb_sha256;  // checked equal to stage 1's above (or stage 1 predates the field)
  m.gate.reset();  // a confidence gate is calibrated for one model: a new one has none until set-gate
  m.training = {{"stage", 2},
                {"data", set.summary()},
                {"backbone", {{"path", backbone_path(c)}, {"version", bb.manifest.version}}},
                {"stage1", prev.manifest.training},
                {"config", c.to_json()},
                {"finished", utc_now_iso()},
                {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()},
                {"final_losses", out.losses},
                {"train_metrics", out.metrics},
                {"feature_cache",
                 {{"aug_variants", variants},
                  {"bytes_in_memory", store.bytes_in_memory()},
                  {"bytes_on_disk", store.bytes_on_disk()}}}};
  scene->to(torch::kCPU);
  models::save_module(out.path, *scene, m);
  spdlog::info("stage 2: scene bundle {} written", out.path);
  return out;
}

}  // namespace reloc::trainer
