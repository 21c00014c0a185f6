// Stage 1 (backbone frozen): the global embedding + pose head + projection head trained with
// L1(t) + beta L1(logq) + w Barlow over positive groups, or the LightLoc classification head
// (k-means clusters on the training positions, CE with label smoothing).
#include <algorithm>
#include <chrono>
#include <filesystem>

#include <spdlog/spdlog.h>

#include "reloc/core/geometry.hpp"
#include "reloc/io/sha256.hpp"
#include "scene_geometry.hpp"
#include "stage_runner.hpp"
#include "stage_util.hpp"
#include "stages.hpp"

namespace reloc::trainer {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

struct Batch {
  torch::Tensor feats;
  models::Offsets off;
};

// `variant[k]`: which cached view of scans[k] (0 = un-augmented).
Batch gather(const FeatureStore& store, const std::vector<std::vector<std::size_t>>& ids, const std::vector<int>& scans,
             const std::vector<int>& variant, torch::Device dev) {
  std::vector<torch::Tensor> f;
  Batch b;
  b.off.push_back(0);
  for (std::size_t k = 0; k < scans.size(); ++k) {
    f.push_back(store.get(ids[static_cast<std::size_t>(scans[k])][static_cast<std::size_t>(variant[k])]).first);
    b.off.push_back(b.off.back() + f.back().size(0));
  }
  b.feats = torch::cat(f, 0).to(dev);
  return b;
}

}  // namespace

StageOutput run_stage1(const JobConfig& c, const JobHooks& hooks) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto& sc = c.stage1;
  if (c.datasets.size() != 1) throw JobError("stage 1 trains one scene: give exactly one --dataset");
  const TrainSet set = load_train_set(c.datasets[0], c.scan_step, c.max_scans);
  const std::string scene_name = checked_scene_name(c, set);
  const int n = static_cast<int>(set.scans.size());
  if (n < 2) throw JobError("stage 1 needs at least 2 training scans, dataset has " + std::to_string(n));
  const torch::Device dev = job_device(c);
  models::BackboneBundle bb = open_backbone(c, dev);
  // The scene's voxel size and solver thresholds (fixed: the job's voxel size; auto: from the scans).
  const SceneGeometry geo = scene_geometry_for(c, set);
  if (geo.mode == "auto")
    spdlog::info(
        "stage 1: scene geometry auto: voxel {:.3f} m (cells {:.2f} m, {:.0f} per scan; limited by {}), "
        "solver thresholds {:.2f} m, from {} scans: {:.0f} points, ranges {:.1f} / {:.1f} m "
        "(median / p90), area {:.0f} m",
        geo.voxel_size, geo.cell_size, geo.median_cells, geo.limited_by, geo.sc2pcr_d_thre, geo.scans,
        geo.median_points, geo.median_range, geo.p90_range, geo.scene_extent);
  else
    spdlog::info("stage 1: scene geometry fixed: voxel {:.3f} m, the Localizer's solver thresholds", geo.voxel_size);
  const models::Profile& p = bb.manifest.profile;
  const bool lightloc = c.global_head == GlobalHead::kLightloc;

  // Targets: mean-centred translation and log-quaternion per scan.
  torch::Tensor t_all = torch::empty({n, 3}), q_all = torch::empty({n, 3});
  auto ta = t_all.accessor<float, 2>(), qa = q_all.accessor<float, 2>();
  std::vector<Eigen::Vector3d> positions;
  for (int i = 0; i < n; ++i) {
    const Pose& pose = set.scans[i].T_world_lidar;
    const Eigen::Vector3d t = pose.translation() - set.coord_mean;
    const Eigen::Vector3d q = quat_to_log(Eigen::Quaterniond(pose.rotation()));
    for (int k = 0; k < 3; ++k) ta[i][k] = static_cast<float>(t[k]), qa[i][k] = static_cast<float>(q[k]);
    positions.push_back(pose.translation());
  }
  KMeans km;
  torch::Tensor cluster_labels;
  if (lightloc) {
    km = kmeans(positions, c.clusters, c.seed);
    cluster_labels = torch::tensor(std::vector<int64_t>(km.labels.begin(), km.labels.end()), torch::kInt64);
  }

  torch::manual_seed(c.seed + 1);
  models::SceneModel scene(p, enum_name(c.global_head), c.lfe, lightloc ? static_cast<int>(km.centres.size()) : 0);
  if (!lightloc) {
    torch::NoGradGuard ng;
    scene->pose->t_scale.fill_(std::max(1.0, t_all.pow(2).mean().sqrt().item<double>()));
  }
  scene->to(dev);
  std::vector<torch::Tensor> params;
  for (torch::nn::Module* m : {lightloc ? static_cast<torch::nn::Module*>(scene->lightloc.get())
                                        : static_cast<torch::nn::Module*>(scene->global.get())})
    for (auto& prm : m->parameters()) params.push_back(prm);
  if (!lightloc)
    for (torch::nn::Module* m :
         {static_cast<torch::nn::Module*>(scene->pose.get()), static_cast<torch::nn::Module*>(scene->proj.get())})
      for (auto& prm : m->parameters()) params.push_back(prm);

  // Positive groups (anchor + nearest scan of each other sequence), truncated to a common size.
  auto groups = positive_groups(set, lightloc ? 0 : c.positives);
  std::size_t gs = groups[0].size();
  for (const auto& g : groups) gs = std::min(gs, g.size());
  for (auto& g : groups) g.resize(gs);
  const int per_step = gs > 1 ? std::max(2, sc.batch / static_cast<int>(gs)) : std::max(2, sc.batch);
  const int anchors = std::min(n, per_step);
  const long steps = std::max(1, n / anchors);

  StageRunner runner(1, c, hooks, *scene, params, steps,
                     lightloc ? std::vector<std::string>{"loss"} : std::vector<std::string>{"loss", "pose", "barlow"},
                     t0);
  FeatureStore store((fs::path(c.out) / "cache" / "stage1_features.bin").string(),
                     static_cast<std::size_t>(c.cache_mem_gb * (1ull << 30)));
  std::vector<std::size_t> all(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) all[static_cast<std::size_t>(i)] = static_cast<std::size_t>(i);
  // View 0 un-augmented, then stage1_aug_variants augmented views (yaw/shift of the input only: the
  // pose target stays), one drawn per scan and step, as the reference draws fresh ones per epoch.
  const int views = 1 + c.stage1_aug_variants;
  const auto ids = cache_features(*bb.net, set, all, c, geo.voxel_size, views, true, 1, store, runner.reporter(), dev);
  spdlog::info("stage 1: features of {} scans x {} views cached ({} MiB in memory, {} MiB on disk)", n, views,
               store.bytes_in_memory() >> 20, store.bytes_on_disk() >> 20);

  // Held out: the dataset's test sequences (up to 128 scans, un-augmented), never trained on. The
  // training views alone hide how far the descriptor's place carries to drives unlike them.
  const TrainSet held = heldout_set(set, 128);
  const int n_held = static_cast<int>(held.scans.size());
  std::vector<std::size_t> held_all(static_cast<std::size_t>(n_held));
  for (int i = 0; i < n_held; ++i) held_all[static_cast<std::size_t>(i)] = static_cast<std::size_t>(i);
  const auto held_ids =
      n_held > 0 ? cache_features(*bb.net, held, held_all, c, geo.voxel_size, 1, true, 2, store, runner.reporter(), dev)
                 : std::vector<std::vector<std::size_t>>{};
  torch::Tensor t_held = torch::empty({n_held, 3}), q_held = torch::empty({n_held, 3}),
                lbl_held = torch::empty({n_held}, torch::kInt64);
  for (int i = 0; i < n_held; ++i) {
    const Eigen::Vector3d t = held.scans[i].T_world_lidar.translation();
    const Eigen::Vector3d q = quat_to_log(Eigen::Quaterniond(held.scans[i].T_world_lidar.rotation()));
    for (int k = 0; k < 3; ++k) {
      t_held[i][k] = static_cast<float>(t[k] - set.coord_mean[k]);
      q_held[i][k] = static_cast<float>(q[k]);
    }
    if (lightloc) lbl_held[i] = static_cast<int64_t>(nearest_centre(km, t));
  }

  // Error of one view of a set: translation (m, mean and median) and rotation (deg, mean) of the
  // pose head, or cluster accuracy (as `mean`) for lightloc. View 1 (augmented) shows what
  // memorising view 0 hides.
  struct ViewError {
    double mean = 0, median = 0, rot_mean_deg = 0;
  };
  auto evaluate_view = [&](const std::vector<std::vector<std::size_t>>& vids, const torch::Tensor& t_ref,
                           const torch::Tensor& q_ref, const torch::Tensor& lbl_ref, int count, int view) {
    torch::NoGradGuard ng;
    scene->eval();
    std::vector<torch::Tensor> errs, rot_errs;
    double correct = 0;
    for (int i0 = 0; i0 < count; i0 += 32) {
      std::vector<int> idx;
      for (int i = i0; i < std::min(count, i0 + 32); ++i) idx.push_back(i);
      const Batch b = gather(store, vids, idx, std::vector<int>(idx.size(), view), dev);
      if (lightloc) {
        const auto pred = scene->lightloc->forward(b.feats, b.off).argmax(1).to(torch::kCPU);
        correct += pred.eq(lbl_ref.narrow(0, i0, pred.size(0))).sum().item<double>();
      } else {
        const auto pred = scene->pose->forward(scene->global->forward(b.feats, b.off));
        errs.push_back((pred.t.to(torch::kCPU) - t_ref.narrow(0, i0, pred.t.size(0))).pow(2).sum(1).sqrt());
        rot_errs.push_back(models::rotation_angle_deg(pred.logq.to(torch::kCPU), q_ref.narrow(0, i0, pred.t.size(0))));
      }
    }
    if (lightloc) return ViewError{correct / count};
    const torch::Tensor e = torch::cat(errs);
    return ViewError{e.mean().item<double>(), e.median().item<double>(), torch::cat(rot_errs).mean().item<double>()};
  };
  auto evaluate = [&]() {
    const char* key = lightloc ? "cluster_accuracy" : "mean_t_err_m";
    const ViewError train = evaluate_view(ids, t_all, q_all, cluster_labels, n, 0);
    json j{{key, train.mean}};
    if (!lightloc) j["mean_r_err_deg"] = train.rot_mean_deg;
    if (views > 1) j[std::string(key) + "_augmented"] = evaluate_view(ids, t_all, q_all, cluster_labels, n, 1).mean;
    if (n_held > 0) {
      const ViewError h = evaluate_view(held_ids, t_held, q_held, lbl_held, n_held, 0);
      j[std::string(key) + "_heldout"] = h.mean;
      if (!lightloc) {
        j["median_t_err_m_heldout"] = h.median;
        j["mean_r_err_deg_heldout"] = h.rot_mean_deg;
      }
      j["heldout_scans"] = n_held;
    }
    return j;
  };
  StageOutput out;
  out.metrics["init"] = evaluate();

  runner.resume();
  const auto dev_t = t_all.to(dev), dev_q = q_all.to(dev);
  const auto dev_lbl = lightloc ? cluster_labels.to(dev) : torch::Tensor();
  std::vector<int> order;
  EpochHooks epoch;
  epoch.begin = [&](int, std::mt19937_64& rng) {
    scene->train();
    order.assign(all.begin(), all.end());
    std::shuffle(order.begin(), order.end(), rng);
  };
  epoch.step = [&](long s, std::mt19937_64& rng) {
    // Row layout: group-major (anchor, positives...) so z.view(G, gs, D) separates the views.
    std::vector<int> idx, view;
    for (int a = 0; a < anchors; ++a) {
      const int anchor = order[static_cast<std::size_t>(s * anchors + a)];
      if (lightloc)
        idx.push_back(anchor);
      else
        idx.insert(idx.end(), groups[anchor].begin(), groups[anchor].end());
    }
    for (std::size_t k = 0; k < idx.size(); ++k) view.push_back(static_cast<int>(rng() % views));
    const Batch b = gather(store, ids, idx, view, dev);
    const auto sel = torch::tensor(std::vector<int64_t>(idx.begin(), idx.end()), torch::kInt64).to(dev);
    if (lightloc) {
      const torch::Tensor loss = models::lightloc_loss(scene->lightloc->forward(b.feats, b.off),
                                                       dev_lbl.index_select(0, sel), c.label_smoothing);
      return StepLoss{loss, {loss.item<double>()}};
    }
    const torch::Tensor g = scene->global->forward(b.feats, b.off);
    const torch::Tensor pl =
        models::pose_loss(scene->pose->forward(g), dev_t.index_select(0, sel), dev_q.index_select(0, sel), c.pose_beta);
    torch::Tensor bl = torch::zeros({}, pl.options());
    if (gs > 1 && c.barlow_weight > 0) {
      const torch::Tensor z = scene->proj->forward(g).view({anchors, static_cast<int64_t>(gs), -1});
      int pairs = 0;
      for (int64_t u = 0; u < static_cast<int64_t>(gs); ++u)
        for (int64_t v = u + 1; v < static_cast<int64_t>(gs); ++v, ++pairs)
          bl = bl + models::barlow_twins_loss(z.select(1, u), z.select(1, v), c.barlow_lambda);
      bl = bl / pairs;
    }
    const torch::Tensor loss = pl + c.barlow_weight * bl;
    return StepLoss{loss, {loss.item<double>(), pl.item<double>(), bl.item<double>()}};
  };
  // Progress of what matters: the held-out error after every epoch (cheap: a forward of <= 128 scans).
  epoch.end = [&](int e) {
    if (n_held == 0) return;
    const ViewError h = evaluate_view(held_ids, t_held, q_held, lbl_held, n_held, 0);
    if (lightloc)
      spdlog::info("stage 1 epoch {}: held-out cluster accuracy {:.1f} % ({} scans)", e, 100 * h.mean, n_held);
    else
      spdlog::info(
          "stage 1 epoch {}: held-out descriptor error {:.2f} m mean, {:.2f} m median, {:.2f} deg mean ({} scans)", e,
          h.mean, h.median, h.rot_mean_deg, n_held);
  };
  runner.train(epoch);
  out.metrics["final"] = evaluate();
  const auto means = runner.last_epoch_means();
  out.losses = lightloc ? json{{"ce", means[0]}} : json{{"loss", means[0]}, {"pose", means[1]}, {"barlow", means[2]}};
  spdlog::info("stage 1: {} -> {}", out.metrics["init"].dump(), out.metrics["final"].dump());

  out.scene = scene_name;
  out.version = make_version();
  out.path = stage1_path(c, scene_name);
  models::BundleManifest m = bb.manifest;
  m.kind = "scene";
  m.scene = scene_name;
  m.version = out.version;
  m.global_head = enum_name(c.global_head);
  m.lfe = c.lfe;
  m.num_clusters = scene->num_clusters;
  m.coord_mean = set.coord_mean;
  m.voxel_size = geo.voxel_size;  // stage 2 and the Localizer follow it
  m.solver = {geo.sc2pcr_d_thre, geo.sc2pcr_inlier_threshold, geo.ransac_inlier_threshold};  // 0 = unset
  m.backbone_sha256 = sha256_file_hex(backbone_path(c));  // servers and stage 2 compare it
  json centres = json::array();
  for (const auto& ctr : km.centres) centres.push_back({ctr.x(), ctr.y(), ctr.z()});
  m.training = {{"stage", 1},
                {"data", set.summary()},
                {"backbone", {{"path", backbone_path(c)}, {"version", bb.manifest.version}}},
                {"config", c.to_json()},
                {"finished", utc_now_iso()},
                {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()},
                {"final_losses", out.losses},
                {"train_metrics", out.metrics},
                {"positives_per_anchor", gs - 1},
                {"scene_geometry", geo.to_json()}};
  if (lightloc) m.training["cluster_centres"] = centres;
  scene->to(torch::kCPU);
  models::save_module(out.path, *scene, m);
  spdlog::info("stage 1: {} written", out.path);
  return out;
}

}  // namespace reloc::trainer
