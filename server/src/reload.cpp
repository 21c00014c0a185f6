// Scene bundles: initial load, SIGHUP rescans and ModelReady events, all loaded on one background
// thread; Localizer::load_scene swaps atomically and keeps the old model when a load throws.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <filesystem>

#include "reloc/io/confined_path.hpp"
#include "reloc/io/sha256.hpp"
#include "reloc/models/bundle.hpp"
#include "reloc/server/versions.hpp"
#include "server_impl.hpp"

namespace reloc::server {

namespace fs = std::filesystem;

namespace {
std::pair<long long, uintmax_t> file_stamp(const std::string& path) {
  std::error_code ec;
  auto t = fs::last_write_time(path, ec);
  auto size = fs::file_size(path, ec);
  return {ec ? 0 : static_cast<long long>(t.time_since_epoch().count()), ec ? 0 : size};
}
}  // namespace

std::vector<std::string> find_scene_bundles(const std::string& dir, std::vector<UnreadableBundle>* unreadable) {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_regular_file() || e.path().extension() != ".safetensors") continue;
    try {
      if (models::read_manifest(e.path().string()).kind == "scene") out.push_back(e.path().string());
    } catch (const std::exception& ex) {
      spdlog::warn("skipping {}: {}", e.path().string(), ex.what());
      if (unreadable) unreadable->push_back({e.path().string(), ex.what()});
    }
  }
  if (ec) spdlog::error("cannot list scenes directory {}: {}", dir, ec.message());
  std::sort(out.begin(), out.end());
  return out;
}

void Server::Impl::note_failure(const std::string& what) {
  ++reload_failures;
  spdlog::error("{}", what);
  std::lock_guard<std::mutex> lock(error_mutex);
  last_reload_error = what;
}

std::string Server::Impl::backbone_problem(const models::BundleManifest& m, const std::string& path,
                                           const ReloadJob* event) const {
  if (!m.backbone_sha256.empty()) {
    if (backbone_sha256.empty() || m.backbone_sha256 == backbone_sha256) return "";
    return "trained against backbone sha256 " + short_hash(m.backbone_sha256) + ", this server runs " +
           short_hash(backbone_sha256) + " (" + opt.backbone_path + ")";
  }
  // Manifests from before the hash: only a ModelReady says which backbone, by path.
  if (!event || event->backbone_path.empty() || opt.backbone_path.empty()) {
    spdlog::info("{}: no backbone hash in its manifest (an older or untrained bundle): backbone not checked", path);
    return "";
  }
  spdlog::info("{}: no backbone hash in its manifest (an older bundle): comparing the announced backbone path", path);
  std::error_code ec;
  if (fs::equivalent(event->backbone_path, opt.backbone_path, ec)) return "";
  return "needs backbone " + event->backbone_path + " but this server runs " + opt.backbone_path +
         " (restart the server with it)";
}

bool Server::Impl::try_load(const std::string& path, const std::string& reason, const ReloadJob* event) {
  attempted[path] = file_stamp(path);
  const std::string shown = event ? event->path : path;
  try {
    // A network event binds its content first: the bytes it announced, or nothing loads.
    if (event) {
      if (event->expect_sha256.empty()) throw std::runtime_error("the event named no content hash (sha256)");
      const std::string sha = sha256_file_hex(path);
      if (sha != event->expect_sha256)
        throw std::runtime_error("its bytes hash to " + short_hash(sha) + ", the event named " +
                                 short_hash(event->expect_sha256));
    }
    // The manifest next: a bundle of another scene or backbone must not replace anything.
    const models::BundleManifest m = models::read_manifest(path);
    if (m.kind != "scene") throw std::runtime_error("kind '" + m.kind + "', expected 'scene'");
    if (event && !event->expect_scene.empty() && m.scene != event->expect_scene)
      throw std::runtime_error("bundle is scene '" + m.scene + "', event named '" + event->expect_scene + "'");
    if (event) {  // a ModelReady
      if (event->expect_version.empty()) throw std::runtime_error("the event announced no version");
      if (m.version != event->expect_version)
        throw std::runtime_error("bundle is version '" + m.version + "', event announced '" + event->expect_version +
                                 "'");
      // A network event may only move a scene forward; an operator rolls back with a rescan.
      // Versions of different forms have no order: the event is trusted then (and logged).
      if (localizer->has_scene(m.scene)) {
        const std::string serving = localizer->scene_info(m.scene).version;
        const std::optional<int> order = compare_versions(m.version, serving);
        if (order && *order <= 0)
          throw std::runtime_error("version '" + m.version + "' is not newer than the served '" + serving + "'");
        if (!order)
          spdlog::info("{}: versions '{}' and the served '{}' have different forms: not ordered", path, m.version,
                       serving);
      }
    }
    const std::string why = backbone_problem(m, path, event);
    if (!why.empty()) throw std::runtime_error(why);
    // Registered before the swap, under the new version: replies name the version they came from.
    const SceneGate gate = choose_gate(opt, m.gate);
    set_gate(m.scene, m.version, gate);
    SceneInfo info;
    try {
      info = localizer->load_scene(path);
    } catch (...) {
      // Unless that version still serves (a failed reload of the same bundle), its gate goes.
      if (!localizer->has_scene(m.scene) || localizer->scene_info(m.scene).version != m.version)
        forget_gate(m.scene, m.version);
      throw;
    }
    ++reloads_total;
    spdlog::info("scene '{}' version {} loaded from {} ({}, {} bytes, voxel {} m)", info.scene, info.version, path,
                 reason, info.bytes, info.voxel_size);
    spdlog::info("scene '{}' confidence gate: {}", info.scene, describe(gate));
  } catch (const std::exception& e) {
    note_failure("bundle " + shown + " rejected (" + reason + "): " + e.what() + "; the previous model keeps serving");
    return false;
  }
  // A server that started with no scene warms up with its first one.
  if (running && !warmed) warm_up();
  return true;
}

int Server::Impl::load_initial(std::size_t& found) {
  std::vector<std::string> paths = opt.scene_bundles;
  if (!opt.scenes_dir.empty()) {
    std::vector<UnreadableBundle> unreadable;
    auto bundles = find_scene_bundles(opt.scenes_dir, &unreadable);
    paths.insert(paths.end(), bundles.begin(), bundles.end());
    // Warned about above; a rescan counts them only once they change.
    for (const auto& u : unreadable) attempted[u.path] = file_stamp(u.path);
  }
  found = paths.size();
  int ok = 0;
  for (const auto& p : paths) ok += try_load(p, "start-up") ? 1 : 0;
  // try_load counted these as swaps; start-up loads are not reloads.
  reloads_total = 0;
  return ok;
}

bool Server::Impl::enqueue_reload(ReloadJob job) {
  {
    std::lock_guard<std::mutex> lock(reload_mutex);
    // One rescan waiting covers every later request for one (so a SIGHUP is never refused);
    // network events beyond the bound are.
    if (job.rescan && std::any_of(reload_jobs.begin(), reload_jobs.end(), [](const ReloadJob& j) { return j.rescan; }))
      return true;
    if (!job.rescan && reload_jobs.size() >= kMaxReloadJobs) return false;
    reload_jobs.push_back(std::move(job));
  }
  reload_cv.notify_all();
  return true;
}

void Server::Impl::reloader_loop() {
  std::unique_lock<std::mutex> lock(reload_mutex);
  while (running) {
    reload_cv.wait_for(lock, std::chrono::milliseconds(200), [&] { return !running || !reload_jobs.empty(); });
    while (running && !reload_jobs.empty()) {
      ReloadJob job = std::move(reload_jobs.front());
      reload_jobs.pop_front();
      lock.unlock();
      run_reload(job);
      lock.lock();
    }
  }
}

void Server::Impl::run_reload(const ReloadJob& job) {
  if (job.rescan) {
    rescan();
    return;
  }
  // ModelReady paths arrive over the network: only bundles under the model root may load, and
  // the resolved path is what gets loaded (a symlink swapped in later is not followed again).
  std::string why;
  const std::string path = confine_to_root(opt.model_root, job.path, why);
  if (path.empty()) {
    note_failure("bundle " + job.path + " rejected (" + job.reason + "): " + why +
                 "; the previous model keeps serving");
    return;
  }
  try_load(path, job.reason, &job);
}

void Server::Impl::rescan() {
  std::vector<std::string> paths = opt.scene_bundles;
  int changed = 0;
  if (!opt.scenes_dir.empty()) {
    std::vector<UnreadableBundle> unreadable;
    auto found = find_scene_bundles(opt.scenes_dir, &unreadable);
    paths.insert(paths.end(), found.begin(), found.end());
    // A new or changed file whose manifest cannot be read (truncated, not a bundle) is a failed
    // load like any other: counted, so an operator sees the SIGHUP did not take.
    for (const auto& u : unreadable) {
      auto it = attempted.find(u.path);
      if (it != attempted.end() && it->second == file_stamp(u.path)) continue;
      ++changed;
      attempted[u.path] = file_stamp(u.path);
      note_failure("bundle " + u.path + " rejected (rescan): " + u.error + "; the previous model keeps serving");
    }
  }
  for (const auto& p : paths) {
    auto it = attempted.find(p);
    if (it != attempted.end() && it->second == file_stamp(p)) continue;  // unchanged since tried
    ++changed;
    try_load(p, "rescan");
  }
  spdlog::info("rescan: {} bundle(s), {} new or changed", paths.size(), changed);
}

void Server::Impl::on_model_ready(const msg::ModelReady& ev) {
  if (localizer->has_scene(ev.scene())) {
    try {
      if (localizer->scene_info(ev.scene()).version == ev.version()) {
        spdlog::info("model-ready {} {}: already serving it", ev.scene(), ev.version());
        return;
      }
    } catch (const std::out_of_range&) {
    }
  }
  spdlog::info("model-ready: scene '{}' version {} at {}", ev.scene(), ev.version(), ev.path());
  ReloadJob job;
  job.path = ev.path();
  job.expect_scene = ev.scene();
  job.expect_version = ev.version();
  job.backbone_path = ev.backbone_path();
  job.expect_sha256 = ev.sha256();
  job.reason = "model-ready " + ev.version();
  if (!enqueue_reload(std::move(job)))
    note_failure("bundle " + ev.path() + " rejected (model-ready " + ev.version() +
                 "): " + std::to_string(kMaxReloadJobs) + " reloads already waiting; the previous model keeps serving");
}

}  // namespace reloc::server
