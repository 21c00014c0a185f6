#include "stage_util.hpp"

#include <ATen/CPUGeneratorImpl.h>
#include <ATen/Parallel.h>

#include <cmath>
#include <ctime>
#include <filesystem>
#include <sstream>
#include <thread>

#include "reloc/io/log.hpp"
#include "reloc/models/threads.hpp"
#include "stages.hpp"

namespace reloc::trainer {

namespace fs = std::filesystem;
using nlohmann::json;

// ---- paths and runtime ------------------------------------------------------------------------

std::string backbone_path(const JobConfig& c) {
  return c.backbone.empty() ? (fs::path(c.out) / "backbone.safetensors").string() : c.backbone;
}
std::string stage1_path(const JobConfig& c, const std::string& scene) {
  return (fs::path(c.out) / (scene + ".stage1.safetensors")).string();
}
std::string scene_path(const JobConfig& c, const std::string& scene) {
  return (fs::path(c.out) / (scene + ".safetensors")).string();
}
std::string checkpoint_path(const JobConfig& c, int stage) {
  return (fs::path(c.out) / "checkpoints" / ("stage" + std::to_string(stage) + ".pt")).string();
}

void setup_runtime(const JobConfig& c) {
  models::set_compute_threads(c.threads);
  try {
    at::set_num_interop_threads(1);  // allowed once per process (the service runs many jobs)
  } catch (const std::exception&) {
  }
  job_device(c);
}

torch::Device job_device(const JobConfig& c) {
  if (c.device == Device::kCuda) {
    if (!torch::cuda::is_available())
      throw JobError("--device cuda: this libtorch build or machine has no CUDA device");
    return torch::Device(torch::kCUDA);
  }
  return torch::Device(torch::kCPU);
}

void seed_epoch(const JobConfig& c, int stage, int epoch) {
  auto rng = make_rng(c.seed, 1000 + static_cast<uint64_t>(stage), static_cast<uint64_t>(epoch));
  torch::manual_seed(rng());
}

// ---- one-cycle ---------------------------------------------------------------------------------

OneCycleLR::OneCycleLR(torch::optim::Optimizer& opt, long total, double lo, double hi, double warm, double final_div)
    : LRScheduler(opt),
      opt_(opt),
      total_(std::max(1L, total)),
      lo_(lo),
      hi_(hi),
      warm_(warm),
      end_(lo / std::max(1.0, final_div)) {
  for (auto& g : opt_.param_groups()) g.options().set_lr(lr_at(0));
}

double OneCycleLR::lr_at(long step) const {
  constexpr double kPi = 3.14159265358979323846;
  const double w = std::floor(warm_ * static_cast<double>(total_));
  const double s = static_cast<double>(std::min(step, total_));
  if (s < w) return lo_ + (hi_ - lo_) * 0.5 * (1 - std::cos(kPi * s / w));
  const double span = std::max(1.0, static_cast<double>(total_) - w);
  return end_ + (hi_ - end_) * 0.5 * (1 + std::cos(kPi * std::min(1.0, (s - w) / span)));
}

// LRScheduler::step() asks for the lrs, then increments step_count_: return the next step's.
std::vector<double> OneCycleLR::get_lrs() {
  return std::vector<double>(opt_.param_groups().size(), lr_at(static_cast<long>(step_count_) + 1));
}

void OneCycleLR::restore(long steps_done) {
  step_count_ = static_cast<unsigned>(steps_done);
  for (auto& g : opt_.param_groups()) g.options().set_lr(lr_at(steps_done));
}

// ---- checkpoints -------------------------------------------------------------------------------

json fingerprint(const JobConfig& c, int stage) {
  json j = c.to_json();
  for (const char* k : {"resume", "progress", "threads", "stage", "device", "cache_mem_gb"}) j.erase(k);
  // "fixed" is what every job did before the field existed: their checkpoints stay resumable.
  if (c.scene_geometry == SceneGeometryMode::kFixed) j.erase("scene_geometry");
  if (c.stage0_init.empty()) j.erase("stage0_init");
  if (c.stage1_bundle.empty()) j.erase("stage1_bundle");
  if (c.global_noise < 0) j.erase("global_noise");  // the profile's value, as before the field
  if (c.regressor_width == 0) j.erase("regressor_width");
  if (c.coord_prior.empty()) j.erase("coord_prior");
  j["checkpoint_stage"] = stage;
  return j;
}

void save_checkpoint(const std::string& path, torch::nn::Module& net, torch::optim::Optimizer& opt,
                     const OneCycleLR& sched, int epoch, const json& fp) {
  fs::create_directories(fs::path(path).parent_path());
  torch::serialize::OutputArchive ar;
  torch::serialize::OutputArchive m, o;
  net.save(m);
  opt.save(o);
  ar.write("model", m);
  ar.write("optimizer", o);
  ar.write("epoch", torch::tensor(static_cast<int64_t>(epoch)));
  ar.write("sched_steps", torch::tensor(static_cast<int64_t>(sched.steps_done())));
  {
    auto gen = at::detail::getDefaultCPUGenerator();
    std::lock_guard<std::mutex> lock(gen.mutex());
    ar.write("rng_cpu", gen.get_state());
  }
  const std::string text = fp.dump();
  ar.write(
      "config",
      torch::from_blob(const_cast<char*>(text.data()), {static_cast<int64_t>(text.size())}, torch::kUInt8).clone());
  const std::string tmp = path + ".tmp";
  ar.save_to(tmp);
  fs::rename(tmp, path);  // readers (and a resume after a crash) never see half a checkpoint
}

int load_checkpoint(const std::string& path, torch::nn::Module& net, torch::optim::Optimizer& opt, OneCycleLR& sched,
                    const json& fp) {
  if (!fs::exists(path)) return 0;
  torch::serialize::InputArchive ar;
  try {
    ar.load_from(path);
  } catch (const std::exception& e) {
    throw JobError(path + ": unreadable checkpoint: " + std::string(e.what()).substr(0, 200));
  }
  torch::Tensor cfg;
  ar.read("config", cfg);
  const std::string text(static_cast<const char*>(cfg.data_ptr()), static_cast<std::size_t>(cfg.numel()));
  if (json::parse(text, nullptr, false) != fp)
    throw JobError(path +
                   ": checkpoint was written by a job with a different config; remove it or "
                   "run without --resume");
  torch::serialize::InputArchive m, o;
  ar.read("model", m);
  ar.read("optimizer", o);
  net.load(m);
  opt.load(o);
  torch::Tensor epoch, steps, rng;
  ar.read("epoch", epoch);
  ar.read("sched_steps", steps);
  ar.read("rng_cpu", rng);
  {
    auto gen = at::detail::getDefaultCPUGenerator();
    std::lock_guard<std::mutex> lock(gen.mutex());
    gen.set_state(rng);
  }
  sched.restore(steps.item<int64_t>());
  return static_cast<int>(epoch.item<int64_t>());
}

void load_checkpoint_weights(const std::string& path, torch::nn::Module& net) {
  if (!fs::exists(path)) throw JobError(path + ": no such checkpoint");
  try {
    torch::serialize::InputArchive ar, m;
    ar.load_from(path);
    ar.read("model", m);
    net.load(m);
  } catch (const std::exception& e) {
    throw JobError(path + ": cannot start from this checkpoint (another profile or head count?): " +
                   std::string(e.what()).substr(0, 200));
  }
}

// ---- feature store -----------------------------------------------------------------------------

FeatureStore::FeatureStore(std::string spill, std::size_t budget) : spill_path_(std::move(spill)), budget_(budget) {}

FeatureStore::~FeatureStore() {
  if (spill_.is_open()) spill_.close();
  std::error_code ec;
  if (disk_bytes_) fs::remove(spill_path_, ec);
}

std::size_t FeatureStore::add(const torch::Tensor& feats, const torch::Tensor& labels) {
  std::lock_guard<std::mutex> lock(mu_);
  Entry e;
  e.rows = feats.size(0);
  e.dim = feats.size(1);
  e.label_dim = labels.size(1);
  const std::size_t bytes = static_cast<std::size_t>(e.rows) * (e.dim + e.label_dim) * sizeof(float);
  if (mem_bytes_ + bytes <= budget_) {
    e.feats = feats.contiguous();
    e.labels = labels.contiguous();
    mem_bytes_ += bytes;
  } else {
    if (!spill_.is_open()) {
      fs::create_directories(fs::path(spill_path_).parent_path());
      spill_.open(spill_path_, std::ios::in | std::ios::out | std::ios::binary | std::ios::trunc);
      if (!spill_) throw std::runtime_error(spill_path_ + ": cannot create the feature cache file");
    }
    const torch::Tensor f = feats.contiguous(), l = labels.contiguous();
    e.offset = disk_bytes_;
    spill_.seekp(static_cast<std::streamoff>(e.offset));
    spill_.write(static_cast<const char*>(f.data_ptr()), static_cast<std::streamsize>(f.nbytes()));
    spill_.write(static_cast<const char*>(l.data_ptr()), static_cast<std::streamsize>(l.nbytes()));
    if (!spill_) throw std::runtime_error(spill_path_ + ": write failed (disk full?)");
    disk_bytes_ += bytes;
  }
  entries_.push_back(std::move(e));
  return entries_.size() - 1;
}

std::pair<torch::Tensor, torch::Tensor> FeatureStore::get(std::size_t id) const {
  std::lock_guard<std::mutex> lock(mu_);
  const Entry& e = entries_.at(id);
  if (e.feats.defined()) return {e.feats, e.labels};
  torch::Tensor f = torch::empty({e.rows, e.dim}, torch::kFloat32);
  torch::Tensor l = torch::empty({e.rows, e.label_dim}, torch::kFloat32);
  spill_.seekg(static_cast<std::streamoff>(e.offset));
  spill_.read(static_cast<char*>(f.data_ptr()), static_cast<std::streamsize>(f.nbytes()));
  spill_.read(static_cast<char*>(l.data_ptr()), static_cast<std::streamsize>(l.nbytes()));
  if (!spill_) throw std::runtime_error(spill_path_ + ": read failed");
  return {f, l};
}

// ---- batches -----------------------------------------------------------------------------------

models::SparseTensor InputBatch::input(torch::Device dev) const {
  std::vector<const VoxelGrid*> g;
  for (const auto& s : scans) g.push_back(&s.grid);
  return models::make_input(g, dev);
}

torch::Tensor InputBatch::labels() const {
  std::size_t n = 0;
  for (const auto& s : scans) n += s.labels.size();
  torch::Tensor t = torch::empty({static_cast<int64_t>(n), 6}, torch::kFloat32);
  float* p = t.data_ptr<float>();
  for (const auto& s : scans)
    for (std::size_t i = 0; i < s.labels.size(); ++i) {
      const Eigen::Vector3f &w = s.labels[i], &l = s.cell_xyz[i];
      *p++ = w.x(), *p++ = w.y(), *p++ = w.z(), *p++ = l.x(), *p++ = l.y(), *p++ = l.z();
    }
  return t;
}

std::vector<std::pair<torch::Tensor, torch::Tensor>> backbone_features(models::BackboneImpl& bb,
                                                                       const InputBatch& batch, torch::Device dev) {
  torch::NoGradGuard no_grad;
  const models::SparseTensor f = bb.forward(batch.input(dev));
  const auto off = f.offsets();
  const torch::Tensor feats = f.feats.to(torch::kCPU);
  const torch::Tensor labels = batch.labels();
  std::vector<std::pair<torch::Tensor, torch::Tensor>> out;
  int64_t lrow = 0;
  for (std::size_t b = 0; b < batch.scans.size(); ++b) {
    const int64_t n = off[b + 1] - off[b];
    if (n != static_cast<int64_t>(batch.scans[b].labels.size()))
      throw std::runtime_error("backbone output rows (" + std::to_string(n) + ") != stride-8 cells (" +
                               std::to_string(batch.scans[b].labels.size()) + ")");
    out.emplace_back(feats.narrow(0, off[b], n).clone(), labels.narrow(0, lrow, n).clone());
    lrow += n;
  }
  return out;
}

models::BackboneBundle open_backbone(const JobConfig& c, torch::Device dev) {
  const std::string path = backbone_path(c);
  if (!fs::exists(path))
    throw JobError("backbone bundle '" + path + "' does not exist (run --stage 0 or pass --backbone PATH)");
  models::BackboneBundle b;
  try {
    b = models::load_backbone(path, dev);
  } catch (const std::exception& e) {
    throw JobError(e.what());
  }
  models::Profile want;
  try {
    want = models::Profile::builtin(c.profile);
  } catch (const std::exception& e) {
    throw JobError(e.what());
  }
  if (!want.same_shape(b.manifest.profile)) {
    // Name the fields: a bundle from an older build of the same profile differs in sizes only.
    std::string diff;
    const json have = b.manifest.profile.to_json(), need = want.to_json();
    for (const auto& [k, v] : need.items())
      if (k != "name" && (!have.contains(k) || have.at(k) != v))
        diff += " " + k + " (" + (have.contains(k) ? have.at(k).dump() : "missing") + " vs " + v.dump() + ")";
    throw JobError("backbone '" + path + "' was trained for profile '" + b.manifest.profile.name +
                   "' with other sizes than the job's '" + c.profile + "':" + diff + "; retrain stage 0");
  }
  if (b.manifest.voxel_size != c.voxel_size)
    throw JobError("backbone '" + path + "' uses voxel size " + std::to_string(b.manifest.voxel_size) +
                   ", the job asks for " + std::to_string(c.voxel_size));
  b.net->eval();
  for (auto& prm : b.net->parameters()) prm.set_requires_grad(false);
  return b;
}

std::vector<std::vector<std::size_t>> cache_features(models::BackboneImpl& bb, const TrainSet& set,
                                                     const std::vector<std::size_t>& scans, const JobConfig& c,
                                                     float voxel_size, int variants, bool first_identity,
                                                     uint64_t stream, FeatureStore& store, StepReporter& rep,
                                                     torch::Device dev) {
  constexpr std::size_t kBatch = 4;
  std::vector<std::vector<std::size_t>> ids(scans.size(), std::vector<std::size_t>(variants));
  std::vector<std::pair<std::size_t, int>> work;  // (position in `scans`, variant)
  for (std::size_t i = 0; i < scans.size(); ++i)
    for (int v = 0; v < variants; ++v) work.emplace_back(i, v);
  for (std::size_t w0 = 0; w0 < work.size(); w0 += kBatch) {
    rep.phase("features", static_cast<long>(w0), static_cast<long>(work.size()));
    InputBatch batch;
    const std::size_t w1 = std::min(work.size(), w0 + kBatch);
    for (std::size_t w = w0; w < w1; ++w) {
      const auto [i, v] = work[w];
      const std::size_t scan = scans[i];
      Augmentation aug;
      if (!(first_identity && v == 0)) {
        auto rng = make_rng(c.seed, stream, scan * 64 + static_cast<std::size_t>(v));
        aug = sample_augmentation(c.augment, rng);
      }
      batch.scans.push_back(
          prepare_scan(set.cloud(scan), set.scans[scan].T_world_lidar, set.coord_mean, voxel_size, aug));
    }
    auto feats = backbone_features(bb, batch, dev);
    for (std::size_t w = w0; w < w1; ++w)
      ids[work[w].first][work[w].second] = store.add(feats[w - w0].first, feats[w - w0].second);
  }
  rep.phase("features", static_cast<long>(work.size()), static_cast<long>(work.size()));
  return ids;
}

std::string checked_scene_name(const JobConfig& c, const TrainSet& set) {
  const std::string s = c.scene.empty() ? set.name : c.scene;
  if (s.empty() || s.size() > 128 || s.find('/') != std::string::npos || s == "." || s == ".." || s == "backbone")
    throw JobError("invalid scene name '" + s + "' (1..128 characters, no '/', not 'backbone')");
  return s;
}

// ---- progress ----------------------------------------------------------------------------------

StepReporter::StepReporter(const JobHooks& hooks, const JobConfig& c, std::string stage, int epochs, long steps)
    : hooks_(hooks),
      stage_(std::move(stage)),
      epochs_(epochs),
      steps_(std::max(1L, steps)),
      bar_enabled_(c.progress),
      start_(std::chrono::steady_clock::now()) {}

void StepReporter::begin_epoch(int epoch) {
  epoch_ = epoch;
  sum_ = 0;
  n_ = 0;
  bar_ = std::make_unique<ProgressBar>(
      "stage " + stage_ + " epoch " + std::to_string(epoch) + "/" + std::to_string(epochs_), steps_, bar_enabled_);
}

void StepReporter::step(long step, double loss) {
  if (hooks_.cancel && hooks_.cancel->load())
    throw JobCancelled("cancelled at stage " + stage_ + " epoch " + std::to_string(epoch_) + " step " +
                       std::to_string(step));
  if (!std::isfinite(loss))
    throw std::runtime_error("stage " + stage_ + ": loss is not finite (" + std::to_string(loss) + ") at epoch " +
                             std::to_string(epoch_) + " step " + std::to_string(step));
  sum_ += loss;
  ++n_;
  ++done_steps_;
  const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const long remaining = static_cast<long>(epochs_ - epoch_) * steps_ + (steps_ - step - 1);
  const double eta = el / static_cast<double>(done_steps_) * static_cast<double>(std::max(0L, remaining));
  std::ostringstream s;
  s.precision(4);
  s << "step " << step + 1 << "/" << steps_ << " loss " << epoch_mean() << " eta " << static_cast<long>(eta) << "s";
  bar_->update(step + 1, s.str());
  if (hooks_.on_progress) {
    Progress p{stage_, "train", epoch_, epochs_, step + 1, steps_, epoch_mean(), eta};
    hooks_.on_progress(p);
  }
}

void StepReporter::end_epoch() {
  std::ostringstream s;
  s.precision(5);
  s << "loss " << epoch_mean();
  if (bar_) bar_->finish(s.str());
}

void StepReporter::phase(const std::string& name, long done, long total) {
  if (hooks_.cancel && hooks_.cancel->load()) throw JobCancelled("cancelled during " + name);
  if (hooks_.on_progress) {
    Progress p{stage_, name, 0, epochs_, done, total, 0.0, 0.0};
    hooks_.on_progress(p);
  }
}

std::string make_version() { return utc_now("%Y%m%dT%H%M%SZ"); }

void copy_state(torch::nn::Module& src, torch::nn::Module& dst) {
  torch::NoGradGuard no_grad;
  auto dp = dst.named_parameters(true);
  for (const auto& p : src.named_parameters(true)) dp[p.key()].copy_(p.value());
  auto db = dst.named_buffers(true);
  for (const auto& b : src.named_buffers(true)) db[b.key()].copy_(b.value());
}

}  // namespace reloc::trainer
