#include "job_queue.hpp"

#include <algorithm>
#include <chrono>
#include <filesystem>

#include <spdlog/spdlog.h>

#include "reloc/io/config.hpp"
#include "reloc/io/sha256.hpp"

namespace reloc::trainer {

namespace fs = std::filesystem;
using nlohmann::json;

std::string confined_path(const std::string& root, const std::string& rel, const std::string& what) {
  if (rel.empty()) throw JobError(what + " is empty");
  const fs::path p(rel);
  if (p.is_absolute()) throw JobError(what + " '" + rel + "' must be relative to the service's root");
  for (const auto& part : p)
    if (part == "..") throw JobError(what + " '" + rel + "' escapes the service's root ('..')");
  return (fs::path(root) / p).lexically_normal().string();
}

JobConfig config_from_request(const JobRequestData& r, const ServiceRoots& roots, std::string* stage1_job) {
  if (r.job_id.empty()) throw JobError("job_id is empty");
  json ov = json::object();
  if (!r.config_json.empty()) {
    try {
      ov = parse_json_text(r.config_json, "config_json");
    } catch (const std::exception& e) {
      throw JobError(std::string("invalid config_json: ") + e.what());
    }
    if (!ov.is_object()) throw JobError("config_json must be a JSON object");
  }
  for (const char* k : {"datasets", "out", "resume"})
    if (ov.contains(k)) throw JobError(std::string("config_json may not set '") + k + "' (use the request fields)");
  // Paths inside the overrides are confined to the roots like the request's own.
  if (ov.contains("backbone")) {
    if (!ov["backbone"].is_string()) throw JobError("config_json: 'backbone' must be a string");
    ov["backbone"] = confined_path(roots.model_root, ov["backbone"].get<std::string>(), "backbone");
  }
  if (ov.contains("stage1_bundle")) {
    if (!ov["stage1_bundle"].is_string()) throw JobError("config_json: 'stage1_bundle' must be a string");
    const std::string p = confined_path(roots.model_root, ov["stage1_bundle"].get<std::string>(), "stage1_bundle");
    if (!fs::is_regular_file(p))
      throw JobError("stage1_bundle '" + ov["stage1_bundle"].get<std::string>() +
                     "' does not exist under the model root");
    ov["stage1_bundle"] = p;
  }
  if (ov.contains("stage1_job")) {
    if (!ov["stage1_job"].is_string() || ov["stage1_job"].get<std::string>().empty())
      throw JobError("config_json: 'stage1_job' must be a job id");
    if (ov.contains("stage1_bundle")) throw JobError("config_json: give 'stage1_job' or 'stage1_bundle', not both");
    if (r.stage != "2")
      throw JobError("stage1_job names what a stage-2 job builds on (this job is stage '" + r.stage + "')");
    if (!stage1_job) throw JobError("config_json: 'stage1_job' is not accepted here");
    *stage1_job = ov["stage1_job"].get<std::string>();
    ov.erase("stage1_job");
  }
  if (ov.contains("backbone_datasets")) {
    if (!ov["backbone_datasets"].is_array()) throw JobError("config_json: 'backbone_datasets' must be an array");
    for (auto& d : ov["backbone_datasets"]) {
      if (!d.is_string()) throw JobError("config_json: 'backbone_datasets' entries must be strings");
      d = confined_path(roots.data_root, d.get<std::string>(), "backbone dataset");
    }
  }
  ov["stage"] = r.stage.empty() ? "all" : r.stage;
  ov["datasets"] = json::array({confined_path(roots.data_root, r.dataset, "dataset")});
  const std::string scene = r.scene.empty() ? fs::path(r.dataset).filename().string() : r.scene;
  ov["scene"] = scene;
  ov["out"] = r.output_dir.empty() ? confined_path(roots.model_root, scene + "/" + r.job_id, "output")
                                   : confined_path(roots.model_root, r.output_dir, "output_dir");
  ov["progress"] = false;
  // Stages 1/2 default to the service's shared backbone.
  if (!ov.contains("backbone") && ov["stage"] != "0" && !ov.contains("backbone_datasets"))
    ov["backbone"] = (fs::path(roots.model_root) / "backbone.safetensors").string();
  try {
    return resolve_config(ov.value("profile", std::string("cpu")), "", ov);
  } catch (const std::exception& e) {
    throw JobError(std::string("invalid config: ") + e.what());
  }
}

JobQueue::JobQueue(ServiceRoots roots, StatusFn on_status, ReadyFn on_ready, QueueLimits limits)
    : roots_(std::move(roots)), limits_(limits), on_status_(std::move(on_status)), on_ready_(std::move(on_ready)) {
  thread_ = std::thread([this] { worker(); });
}

JobQueue::~JobQueue() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
    cancel_running_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void JobQueue::submit(const JobRequestData& r) {
  JobStatusData st;
  st.job_id = r.job_id;
  st.stage = r.stage;
  Item it{r, {}, {}};
  std::unique_lock<std::mutex> lock(mu_, std::defer_lock);
  try {
    it.cfg = config_from_request(r, roots_, &it.stage1_job);
    lock.lock();
    for (const auto& q : queue_)
      if (q.req.job_id == r.job_id) return;  // a re-delivered request: already queued
    if (running_id_ == r.job_id) return;
    // Jobs run in order, so a stage-1 job still queued or running is done by the time this starts.
    if (!it.stage1_job.empty() && !known(it.stage1_job))
      throw JobError("stage1_job '" + it.stage1_job +
                     "' is not a job of this service (it knows the jobs since it "
                     "started; name the bundle with stage1_bundle instead)");
    if (queue_.size() >= limits_.max_queued)
      throw JobError("the queue is full (" + std::to_string(queue_.size()) + " jobs waiting); submit again later");
    const auto mine =
        std::count_if(queue_.begin(), queue_.end(), [&](const Item& q) { return q.req.requester == r.requester; });
    if (static_cast<std::size_t>(mine) >= limits_.max_queued_per_requester)
      throw JobError("requester '" + r.requester + "' has " + std::to_string(mine) +
                     " jobs waiting, the most one requester may queue; submit again when one has started");
  } catch (const std::exception& e) {
    if (lock.owns_lock()) lock.unlock();
    st.state = JobStateKind::kFailed;
    st.message = e.what();
    spdlog::warn("job {} rejected: {}", r.job_id, st.message);
    on_status_(st);
    return;
  }
  queue_.push_back(std::move(it));
  spdlog::info("job {} queued (stage {}, dataset {})", r.job_id, r.stage, r.dataset);
  publish_positions();
  cv_.notify_all();
}

void JobQueue::publish_positions() {
  int pos = running_id_.empty() ? 0 : 1;
  for (const auto& q : queue_) {
    JobStatusData st;
    st.job_id = q.req.job_id;
    st.stage = enum_name(q.cfg.stage);
    st.state = JobStateKind::kQueued;
    st.queue_position = ++pos;
    st.message = "queued at position " + std::to_string(pos);
    on_status_(st);
  }
}

bool JobQueue::cancel(const std::string& id) {
  std::lock_guard<std::mutex> lock(mu_);
  if (running_id_ == id) {
    cancel_running_ = true;
    return true;
  }
  for (auto it = queue_.begin(); it != queue_.end(); ++it)
    if (it->req.job_id == id) {
      JobStatusData st;
      st.job_id = id;
      st.stage = enum_name(it->cfg.stage);
      st.state = JobStateKind::kCancelled;
      st.message = "cancelled while queued";
      remember_finished(id, {JobStateKind::kCancelled, {}});
      queue_.erase(it);
      on_status_(st);
      publish_positions();
      return true;
    }
  return false;
}

void JobQueue::remember_finished(const std::string& id, Finished f) {
  if (finished_.insert_or_assign(id, std::move(f)).second) finished_order_.push_back(id);
  while (finished_order_.size() > limits_.max_finished) {
    finished_.erase(finished_order_.front());
    finished_order_.pop_front();
  }
}

bool JobQueue::known(const std::string& id) const {
  if (running_id_ == id || finished_.count(id)) return true;
  return std::any_of(queue_.begin(), queue_.end(), [&](const Item& q) { return q.req.job_id == id; });
}

std::string JobQueue::stage1_of(const std::string& id) const {
  std::lock_guard<std::mutex> lock(mu_);
  const auto f = finished_.find(id);
  if (f == finished_.end()) throw JobError("stage1_job '" + id + "' is unknown to this service");
  if (f->second.state != JobStateKind::kDone)
    throw JobError(std::string("stage1_job '") + id + "' did not finish (" +
                   (f->second.state == JobStateKind::kFailed ? "failed" : "cancelled") + ")");
  if (f->second.stage1_path.empty()) throw JobError("stage1_job '" + id + "' ran no stage 1");
  return f->second.stage1_path;
}

std::size_t JobQueue::pending() const {
  std::lock_guard<std::mutex> lock(mu_);
  return queue_.size() + (running_id_.empty() ? 0 : 1);
}

void JobQueue::worker() {
  while (true) {
    Item it;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [&] { return stop_ || !queue_.empty(); });
      if (stop_) return;
      it = std::move(queue_.front());
      queue_.pop_front();
      running_id_ = it.req.job_id;
      cancel_running_ = false;
      publish_positions();
    }
    JobStatusData st;
    st.job_id = it.req.job_id;
    st.stage = enum_name(it.cfg.stage);
    Finished fin{JobStateKind::kFailed, {}};
    st.state = JobStateKind::kRunning;
    st.message = "started";
    st.output = it.cfg.out;
    on_status_(st);
    auto last = std::chrono::steady_clock::now() - std::chrono::seconds(1);
    JobHooks hooks;
    hooks.cancel = &cancel_running_;
    hooks.on_progress = [&](const Progress& p) {
      const auto now = std::chrono::steady_clock::now();
      if (now - last < std::chrono::milliseconds(200) && p.step != p.steps) return;  // ~5 Hz
      last = now;
      st.stage = p.stage;
      st.epoch = p.epoch;
      st.epochs = p.epochs;
      st.step = p.step;
      st.steps = p.steps;
      st.loss = p.loss;
      st.eta_s = p.eta_s;
      st.message = p.phase == "train" ? "training" : p.phase;
      on_status_(st);
    };
    try {
      if (!it.stage1_job.empty()) {
        it.cfg.stage1_bundle = stage1_of(it.stage1_job);
        spdlog::info("job {} builds on job {}: {}", st.job_id, it.stage1_job, it.cfg.stage1_bundle);
      }
      const JobResult r = run_job(it.cfg, hooks);
      fin = {JobStateKind::kDone, r.stage1_path};
      st.state = JobStateKind::kDone;
      st.output = r.scene_path.empty() ? r.backbone_path : r.scene_path;
      st.message = "done in " + std::to_string(static_cast<int>(r.seconds)) + " s; losses " + r.final_losses.dump();
      st.eta_s = 0;
      on_status_(st);
      if (!r.scene_path.empty() && it.cfg.runs(2))
        on_ready_({r.scene, r.version, fs::absolute(r.scene_path).string(), fs::absolute(r.backbone_path).string(),
                   sha256_file_hex(r.scene_path)});
      spdlog::info("job {} done: {}", st.job_id, st.output);
    } catch (const JobCancelled& e) {
      fin.state = st.state = JobStateKind::kCancelled;
      st.message = e.what();
      on_status_(st);
      spdlog::info("job {} cancelled", st.job_id);
    } catch (const std::exception& e) {
      // A bad job fails alone; the service takes the next one.
      st.state = JobStateKind::kFailed;
      st.message = e.what();
      on_status_(st);
      spdlog::warn("job {} failed: {}", st.job_id, st.message);
    }
    std::lock_guard<std::mutex> lock(mu_);
    remember_finished(st.job_id, fin);
    running_id_.clear();
  }
}

}  // namespace reloc::trainer
