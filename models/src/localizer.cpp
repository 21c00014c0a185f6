// The query pipeline behind localizer.hpp: one backbone pass for the whole batch (scans of several
// scenes concatenated with a batch index), then per-scene heads, then one solver call per scan.
#include "reloc/models/localizer.hpp"
#include "reloc/models/threads.hpp"

#include <chrono>
#include <filesystem>
#include <map>
#include <mutex>
#include <thread>

#include "reloc/core/elapsed.hpp"
#include "reloc/core/voxelize.hpp"
#include "reloc/models/model_io.hpp"

namespace reloc {

namespace {

using Clock = std::chrono::steady_clock;

constexpr int kOutputStride = 8;
constexpr int kMinCells = 3;  // fewer stride-8 cells cannot constrain a pose

struct LoadedScene {
  models::SceneBundle bundle;
  SceneInfo info;
  Sc2PcrParams sc2pcr;  // LocalizerOptions' with this scene's thresholds applied (see localizer.hpp)
  RansacParams ransac;
};

// Applies a scene manifest's thresholds (where set) over the options', unless they override.
void apply_scene_thresholds(const models::SolverThresholds& t, const LocalizerOptions& opt, LoadedScene& s) {
  s.sc2pcr = opt.sc2pcr;
  s.ransac = opt.ransac;
  s.info.scene_thresholds = !opt.override_scene_geometry && !t.empty();
  if (s.info.scene_thresholds) {
    if (t.sc2pcr_d_thre > 0) s.sc2pcr.d_thre = t.sc2pcr_d_thre;
    if (t.sc2pcr_inlier_threshold > 0) s.sc2pcr.inlier_threshold = t.sc2pcr_inlier_threshold;
    if (t.ransac_inlier_threshold > 0) s.ransac.inlier_threshold = t.ransac_inlier_threshold;
  }
  s.info.sc2pcr_d_thre = s.sc2pcr.d_thre;
  s.info.sc2pcr_inlier_threshold = s.sc2pcr.inlier_threshold;
  s.info.ransac_inlier_threshold = s.ransac.inlier_threshold;
}

class LocalizerImpl final : public Localizer {
 public:
  LocalizerImpl(const std::string& backbone_path, const LocalizerOptions& opt)
      : opt_(opt), device_(parse_device(opt.device)) {
    const int threads = models::set_compute_threads(opt.threads);
    try {
      at::set_num_interop_threads(threads);
    } catch (const std::exception&) {
      // Only settable once per process, before any inter-op work: keep the first setting.
    }
    if (opt.solver == SolverKind::kSc2Pcr) {
      const std::string e = opt.sc2pcr.validate();
      if (!e.empty()) throw std::invalid_argument("LocalizerOptions.sc2pcr: " + e);
    } else {
      const std::string e = opt.ransac.validate();
      if (!e.empty()) throw std::invalid_argument("LocalizerOptions.ransac: " + e);
    }
    if (opt.max_cells < -1) throw std::invalid_argument("LocalizerOptions.max_cells must be >= -1");
    backbone_ = models::load_backbone(backbone_path, device_);
    max_cells_ = opt.max_cells >= 0 ? opt.max_cells : backbone_.manifest.profile.max_cells;
  }

  SceneInfo load_scene(const std::string& path) override {
    auto s = std::make_shared<LoadedScene>();
    s->bundle = models::load_scene(path, backbone_.manifest, device_);  // throws: old one stays
    const auto& m = s->bundle.manifest;
    s->info.scene = m.scene;
    s->info.version = m.version;
    s->info.profile = m.profile.name;
    s->info.global_head = m.global_head;
    s->info.lfe = m.lfe;
    s->info.voxel_size = m.voxel_size;  // the scene's (load_scene fills in the backbone's if unset)
    s->info.bytes = s->bundle.bytes;
    s->info.path = path;
    apply_scene_thresholds(m.solver, opt_, *s);
    const std::string e = opt_.solver == SolverKind::kSc2Pcr ? s->sc2pcr.validate() : s->ransac.validate();
    if (!e.empty()) throw BundleError(path + ": solver thresholds: " + e);
    std::lock_guard<std::mutex> lock(mu_);
    scenes_[m.scene] = s;  // in-flight queries keep their shared_ptr to the old model
    return s->info;
  }

  bool has_scene(const std::string& scene) const override {
    std::lock_guard<std::mutex> lock(mu_);
    return scenes_.count(scene) > 0;
  }

  SceneInfo scene_info(const std::string& scene) const override {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = scenes_.find(scene);
    if (it == scenes_.end()) throw std::out_of_range("scene '" + scene + "' is not loaded");
    return it->second->info;
  }

  std::vector<SceneInfo> scenes() const override {
    std::lock_guard<std::mutex> lock(mu_);
    std::vector<SceneInfo> out;
    for (const auto& [k, s] : scenes_) out.push_back(s->info);
    return out;
  }

  std::size_t backbone_bytes() const override { return backbone_.bytes; }

  std::vector<LocalizeResult> localize(const std::vector<LocalizeQuery>& batch, bool keep) const override;

 private:
  static torch::Device parse_device(const std::string& d) {
    if (d == "cpu") return torch::kCPU;
    if (d == "cuda") {
      if (!torch::cuda::is_available())
        throw std::invalid_argument("device 'cuda' requested but this libtorch/machine has no CUDA");
      return torch::kCUDA;
    }
    throw std::invalid_argument("device must be 'cpu' or 'cuda', got '" + d + "'");
  }

  SolverResult solve(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                     const LoadedScene& scene) const {
    return opt_.solver == SolverKind::kSc2Pcr ? solve_sc2pcr(src, dst, scene.sc2pcr)
                                              : solve_ransac(src, dst, scene.ransac);
  }

  std::shared_ptr<LoadedScene> find(const std::string& scene) const {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = scenes_.find(scene);
    return it == scenes_.end() ? nullptr : it->second;
  }

  LocalizerOptions opt_;
  torch::Device device_;
  int max_cells_ = 0;  // resolved LocalizerOptions::max_cells
  mutable models::BackboneBundle backbone_;  // forward() is non-const in libtorch; eval mode, no state change
  mutable std::mutex mu_;
  std::map<std::string, std::shared_ptr<LoadedScene>> scenes_;
};

struct Work {
  std::size_t query = 0;
  std::shared_ptr<LoadedScene> scene;
  VoxelGrid grid;
  PooledCells cells;
  std::vector<Eigen::Vector3f> lidar;  // per stride-8 cell: mean LiDAR-frame point
  static_assert(sizeof(Eigen::Vector3f) == 3 * sizeof(float), "cells are read as a [n, 3] tensor");
  int batch_row = 0;  // index in the backbone batch
  std::vector<int64_t> rows;  // cells that become correspondences (max_cells); empty = all
};

// `cap` cells evenly spread over the scan's sorted cell list (all of them when it has no more).
std::vector<int64_t> spread_rows(int64_t n, int cap) {
  std::vector<int64_t> rows;
  if (cap <= 0 || n <= cap) return rows;
  rows.reserve(static_cast<std::size_t>(cap));
  for (int64_t i = 0; i < cap; ++i) rows.push_back(i * n / cap);
  return rows;
}

std::vector<LocalizeResult> LocalizerImpl::localize(const std::vector<LocalizeQuery>& batch, bool keep) const {
  const auto t_call = Clock::now();
  std::vector<LocalizeResult> results(batch.size());
  std::vector<Work> work;
  for (std::size_t q = 0; q < batch.size(); ++q) {
    LocalizeResult& r = results[q];
    r.scene = batch[q].scene;
    const auto t0 = Clock::now();
    Work w;
    w.query = q;
    w.scene = find(batch[q].scene);
    if (!w.scene) {
      r.status = LocalizeStatus::kUnknownScene;
      r.error = "unknown scene '" + batch[q].scene + "'";
      continue;
    }
    r.model_version = w.scene->info.version;
    if (!batch[q].cloud) {
      r.status = LocalizeStatus::kBadInput;
      r.error = "no point cloud";
      continue;
    }
    r.num_points = static_cast<int>(batch[q].cloud->size());
    r.voxel_size = w.scene->bundle.manifest.voxel_size;  // per scene: one batch may mix sizes
    w.grid = voxelize(*batch[q].cloud, r.voxel_size);
    r.num_voxels = static_cast<int>(w.grid.size());
    w.cells = pool_to_stride(w.grid.coords, kOutputStride);
    w.lidar = pool_mean(w.cells, w.grid.mean);
    r.timings.voxelize_ms = ms_since(t0);
    if (static_cast<int>(w.cells.coords.size()) < kMinCells) {
      r.status = LocalizeStatus::kBadInput;
      r.error = "too few voxels: " + std::to_string(r.num_voxels) + " voxels in " +
                std::to_string(w.cells.coords.size()) + " stride-8 cells (need " + std::to_string(kMinCells) + ")";
      continue;
    }
    w.batch_row = static_cast<int>(work.size());
    w.rows = spread_rows(static_cast<int64_t>(w.cells.coords.size()), max_cells_);
    work.push_back(std::move(w));
  }
  if (work.empty()) return results;

  c10::InferenceMode inference;
  // One backbone pass over every valid scan.
  auto t0 = Clock::now();
  std::vector<const VoxelGrid*> grids;
  for (const Work& w : work) grids.push_back(&w.grid);
  torch::Tensor feats;
  models::Offsets off;
  try {
    const models::SparseTensor x = models::make_input(grids, device_);
    const models::SparseTensor f = backbone_.net->forward(x);
    feats = f.feats;
    off = f.offsets();
  } catch (const std::exception& e) {
    for (const Work& w : work) {
      results[w.query].status = LocalizeStatus::kInternal;
      results[w.query].error = std::string("backbone: ") + e.what();
    }
    return results;
  }
  const double backbone_ms = ms_since(t0);

  // Heads per scene on that scene's rows.
  std::map<const LoadedScene*, std::vector<const Work*>> by_scene;
  for (const Work& w : work) by_scene[w.scene.get()].push_back(&w);
  std::vector<torch::Tensor> pred(work.size());
  for (auto& [scene, items] : by_scene) {
    // The LFE attends over every cell of a scan; the regressor runs on the kept rows (w.rows).
    std::vector<torch::Tensor> parts, xyz_parts, rows;
    models::Offsets so{0}, ko{0};
    bool capped = false;
    for (const Work* w : items) {
      const int64_t n = off[w->batch_row + 1] - off[w->batch_row];
      parts.push_back(feats.narrow(0, off[w->batch_row], n));
      so.push_back(so.back() + n);
      const bool cap = !w->rows.empty() && static_cast<int64_t>(w->cells.coords.size()) == n;
      capped = capped || cap;
      rows.push_back(cap ? torch::from_blob(const_cast<int64_t*>(w->rows.data()),
                                            {static_cast<int64_t>(w->rows.size())}, torch::kInt64)
                         : torch::arange(n, torch::kInt64));
      ko.push_back(ko.back() + rows.back().size(0));
      if (static_cast<int64_t>(w->lidar.size()) == n) {
        const torch::Tensor xyz =
            torch::from_blob(const_cast<float*>(w->lidar.data()->data()), {n, 3}, torch::kFloat32);
        xyz_parts.push_back(cap ? xyz.index_select(0, rows.back()) : xyz);
      }
    }
    if (!capped) rows.clear();  // every cell: the plain path
    const torch::Tensor fs = parts.size() == 1 ? parts[0] : torch::cat(parts, 0);
    // Cell count mismatches are reported per scan below; the regressor then gets no cell points.
    const torch::Tensor cell_xyz =
        xyz_parts.size() == items.size() ? torch::cat(xyz_parts, 0).to(device_) : torch::Tensor();
    models::SceneModelImpl& net = *items.front()->scene->bundle.net;
    PhaseTimings pt;
    torch::Tensor xyz;
    try {
      auto t = Clock::now();
      const torch::Tensor g = net.descriptor(fs, so);
      pt.global_ms = ms_since(t);
      t = Clock::now();
      const torch::Tensor loc = net.local(fs, so, rows);
      pt.lfe_ms = ms_since(t);
      t = Clock::now();
      xyz = net.regress(g, loc, capped ? ko : so, cell_xyz).to(torch::kCPU).contiguous();
      pt.regressor_ms = ms_since(t);
    } catch (const std::exception& e) {
      for (const Work* w : items) {
        results[w->query].status = LocalizeStatus::kInternal;
        results[w->query].error = std::string("scene model: ") + e.what();
      }
      continue;
    }
    const models::Offsets& po = capped ? ko : so;
    for (std::size_t i = 0; i < items.size(); ++i) {
      LocalizeResult& r = results[items[i]->query];
      r.timings.backbone_ms = backbone_ms;
      r.timings.global_ms = pt.global_ms;
      r.timings.lfe_ms = pt.lfe_ms;
      r.timings.regressor_ms = pt.regressor_ms;
      pred[static_cast<std::size_t>(items[i]->batch_row)] = xyz.narrow(0, po[i], po[i + 1] - po[i]);
    }
  }

  // Correspondences and the solver, per scan.
  for (const Work& w : work) {
    LocalizeResult& r = results[w.query];
    if (!pred[static_cast<std::size_t>(w.batch_row)].defined()) continue;  // its head failed (above)
    const torch::Tensor& p = pred[static_cast<std::size_t>(w.batch_row)];
    const std::size_t expect = w.rows.empty() ? w.cells.coords.size() : w.rows.size();
    if (p.size(0) != static_cast<int64_t>(expect)) {
      r.status = LocalizeStatus::kInternal;
      r.error =
          "internal: backbone produced " + std::to_string(p.size(0)) + " cells, expected " + std::to_string(expect);
      continue;
    }
    const auto t = Clock::now();
    std::vector<Eigen::Vector3f> kept;
    for (int64_t i : w.rows) kept.push_back(w.lidar[static_cast<std::size_t>(i)]);
    const std::vector<Eigen::Vector3f>& lidar = w.rows.empty() ? w.lidar : kept;
    const Eigen::Vector3d mean = w.scene->bundle.manifest.coord_mean;
    const float* pp = p.data_ptr<float>();
    std::vector<Eigen::Vector3d> src(lidar.size()), dst(lidar.size());
    for (std::size_t i = 0; i < lidar.size(); ++i) {
      src[i] = lidar[i].cast<double>();
      dst[i] = Eigen::Vector3d(pp[3 * i], pp[3 * i + 1], pp[3 * i + 2]) + mean;
    }
    r.num_correspondences = static_cast<int>(src.size());
    // A track's prediction (issue #16): the solver sees only the pairs it explains.
    std::vector<int> sel;
    if (const PosePrior* prior = batch[w.query].prior) sel = select_by_prior(src, dst, *prior);
    if (!sel.empty() && sel.size() < src.size()) {
      std::vector<Eigen::Vector3d> sub_src, sub_dst;
      for (int i : sel) {
        sub_src.push_back(src[static_cast<std::size_t>(i)]);
        sub_dst.push_back(dst[static_cast<std::size_t>(i)]);
      }
      r.solve = solve(sub_src, sub_dst, *w.scene);
      for (int& i : r.solve.inliers) i = sel[static_cast<std::size_t>(i)];  // back to the scan's pairs
      r.num_prior_kept = static_cast<int>(sel.size());
    } else {
      r.solve = solve(src, dst, *w.scene);
    }
    r.timings.solver_ms = ms_since(t);
    r.ok = r.solve.valid;
    r.status = r.ok ? LocalizeStatus::kOk : LocalizeStatus::kNoPose;
    if (!r.ok) r.error = "solver: " + r.solve.reason;
    if (keep) {
      r.corr_lidar = lidar;
      r.corr_world.resize(dst.size());
      for (std::size_t i = 0; i < dst.size(); ++i) r.corr_world[i] = dst[i].cast<float>();
    }
    r.timings.total_ms = ms_since(t_call);
  }
  return results;
}

}  // namespace

std::unique_ptr<Localizer> Localizer::open(const std::string& backbone_path, const LocalizerOptions& options) {
  return std::make_unique<LocalizerImpl>(backbone_path, options);
}

}  // namespace reloc
