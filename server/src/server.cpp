#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>
#include <stdexcept>

#include "reloc/dds/motion.hpp"
#include "reloc/io/sha256.hpp"
#include "reloc/core/elapsed.hpp"
#include "ros2_front.hpp"
#include "server_impl.hpp"

namespace reloc::server {

using eprosima::fastrtps::types::ReturnCode_t;

namespace {
void set_stamp(msg::Time& t) {
  const auto ns =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
  t.sec(static_cast<int32_t>(ns / 1000000000));
  t.nanosec(static_cast<uint32_t>(ns % 1000000000));
}
}  // namespace

Server::Impl::Impl(ServerOptions o, std::shared_ptr<Localizer> l)
    : opt(std::move(o)),
      localizer(std::move(l)),
      queue(opt.queue_capacity),
      duplicates(opt.max_robots, opt.duplicate_window),
      tracks(opt.tracks) {}
Server::Impl::~Impl() = default;

Server::Server(ServerOptions options, std::shared_ptr<Localizer> localizer) {
  if (!localizer) throw std::invalid_argument("server needs a localizer");
  if (options.server_id.empty()) {
    char host[256] = {0};
    gethostname(host, sizeof(host) - 1);
    options.server_id = std::string(host) + "-" + std::to_string(::getpid());
  }
  if (options.workers <= 0) options.workers = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  if (options.queue_capacity == 0) throw std::invalid_argument("queue capacity must be > 0");
  if (options.max_batch == 0) throw std::invalid_argument("max batch must be > 0");
  if (!(options.heartbeat_s > 0)) throw std::invalid_argument("heartbeat period must be > 0");
  if (!options.ros2_odometry_topic.empty()) {
    const std::string name = normalize_ros2_namespace(options.ros2_odometry_topic);
    if (name.empty() || name != options.ros2_odometry_topic)
      throw std::invalid_argument("--ros2-odometry '" + options.ros2_odometry_topic +
                                  "': a topic name relative to the robot's namespace, e.g. odom");
    if (const std::string bad = options.ros2_odometry.validate(); !bad.empty())
      throw std::invalid_argument("--ros2-odometry: " + bad);
  }
  if (options.model_root.empty())
    options.model_root = !options.scenes_dir.empty()
                             ? options.scenes_dir
                             : std::filesystem::path(options.backbone_path).parent_path().string();
  impl_ = std::make_unique<Impl>(std::move(options), std::move(localizer));
}

Server::~Server() { stop(); }
const std::string& Server::server_id() const { return impl_->opt.server_id; }
uint64_t Server::replies_with(msg::ReplyStatus status) const { return impl_->stats.count(status); }

void Server::start() {
  Impl& s = *impl_;
  // Scenes name their backbone by content: a copy of the same bytes at another path is the same.
  if (!s.opt.backbone_path.empty()) {
    s.backbone_sha256 = sha256_file_hex(s.opt.backbone_path);
    spdlog::info("backbone {} sha256 {}", s.opt.backbone_path, short_hash(s.backbone_sha256));
  }
  std::size_t found = 0;
  const int loaded = s.load_initial(found);
  // Bundles that were there but all failed are a misconfiguration, not an empty deployment.
  if (loaded == 0 && found > 0)
    throw std::runtime_error("none of the " + std::to_string(found) + " scene bundle(s) could be loaded (see above)");
  if (loaded == 0)
    spdlog::warn(
        "serving 0 scenes: no scene bundle yet; requests get unknown_scene until one loads (a "
        "ModelReady from `reloc_trainer serve` for a bundle under the model root {}, or SIGHUP after "
        "adding bundles to --scenes)",
        s.opt.model_root);
  s.warm_up();
  s.participant = std::make_unique<dds::Participant>(s.opt.dds, "reloc_server/" + s.opt.server_id);
  auto* req_t = s.participant->topic<msg::ScanRequestPubSubType>(dds::kScanRequestTopic);
  auto* rep_t = s.participant->topic<msg::PoseReplyPubSubType>(dds::kPoseReplyTopic);
  auto* st_t = s.participant->topic<msg::ServerStatusPubSubType>(dds::kServerStatusTopic);
  auto* mr_t = s.participant->topic<msg::ModelReadyPubSubType>(dds::kModelReadyTopic);
  s.reply_writer = s.participant->writer(rep_t, dds::kReplyWriterQos);
  s.status_writer = s.participant->writer(st_t, dds::kStatusWriterQos);
  // Tracking's topics are optional: a deployment whose permissions predate them serves every
  // robot alone (and says so) instead of not starting.
  fdds::Topic* hint_t = nullptr;
  try {
    hint_t = s.participant->topic<msg::MotionHintPubSubType>(dds::kMotionHintTopic);
    s.track_writer = s.participant->writer(s.participant->topic<msg::TrackReplyPubSubType>(dds::kTrackReplyTopic),
                                           dds::kReplyWriterQos);
  } catch (const std::exception& e) {
    spdlog::warn("tracking off (robots are served scan by scan): {}", e.what());
    hint_t = nullptr;
  }
  // Made before the workers (they read s.ros2 on every reply); its DDS entities come later.
  if (!s.opt.ros2_robots.empty() || !s.opt.ros2_discover.empty()) s.ros2 = std::make_unique<Ros2Front>(s);
  s.running = true;
  s.accepting = true;
  for (int i = 0; i < s.opt.workers; ++i) s.workers.emplace_back([&s] { s.worker_loop(); });
  s.reloader = std::thread([&s] { s.reloader_loop(); });
  // Readers once everything that answers a request runs; the first heartbeat after them, so a
  // client that re-addresses its requests on seeing it finds a reader to take them.
  fdds::StatusMask data = fdds::StatusMask::data_available();
  s.request_reader = s.participant->reader(req_t, dds::kRequestReaderQos, &s, data);
  s.model_ready_reader = s.participant->reader(mr_t, dds::kEventReaderQos, &s, data);
  if (hint_t && s.track_writer) {
    try {
      s.hint_reader = s.participant->reader(hint_t, dds::kRequestReaderQos, &s, data);
    } catch (const std::exception& e) {
      spdlog::warn("tracking off (robots are served scan by scan): {}", e.what());
    }
  }
  if (s.ros2) s.ros2->start();  // its writers, then its readers
  s.publish_status();
  s.heartbeat = std::thread([&s] { s.heartbeat_loop(); });
  spdlog::info("server {} ready: domain {}, profile {}, {} scene(s), {} worker(s), queue {}, batch {}", s.opt.server_id,
               s.participant->config().domain, s.participant->config().profile, loaded, s.opt.workers,
               s.opt.queue_capacity, s.opt.max_batch);
}

// One query on a synthetic street before the readers open: the first pass through libtorch
// allocates its pools and thread teams (about 1 s on 2 cores), which a robot's first request after
// a restart would otherwise wait for.
void Server::Impl::warm_up() {
  const auto t0 = std::chrono::steady_clock::now();
  PointCloud cloud;
  for (int i = 0; i < 4000; ++i) {
    const float a = static_cast<float>(i) * 0.0157f, r = 6.f + static_cast<float>(i % 7);
    cloud.push_back(Eigen::Vector3f(r * std::cos(a), r * std::sin(a), static_cast<float>(i % 11) * 0.3f - 1.5f));
  }
  const auto scenes = localizer->scenes();
  if (scenes.empty()) return;  // the first scene to load warms up (try_load)
  warmed = true;
  localizer->localize({LocalizeQuery{scenes.front().scene, &cloud}});  // the result does not matter
  spdlog::info("warm-up query took {:.0f} ms",
               std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
}

void Server::stop() {
  if (!impl_) return;
  Impl& s = *impl_;
  if (!s.running.exchange(false)) return;
  s.accepting = false;
  // Listeners off first so no request slips in, then drain: queued requests still get replies.
  if (s.request_reader) s.request_reader->set_listener(nullptr);
  if (s.model_ready_reader) s.model_ready_reader->set_listener(nullptr);
  if (s.hint_reader) s.hint_reader->set_listener(nullptr);
  if (s.ros2) s.ros2->stop();
  s.queue.close();
  for (auto& w : s.workers) w.join();
  s.workers.clear();
  s.reload_cv.notify_all();
  if (s.reloader.joinable()) s.reloader.join();
  if (s.heartbeat.joinable()) s.heartbeat.join();
  s.participant->shutdown();
  spdlog::info("server {} stopped after {} request(s)", s.opt.server_id, s.stats.snapshot().requests_total);
}

void Server::request_rescan() {
  ReloadJob job;
  job.rescan = true;
  job.reason = "rescan";
  impl_->enqueue_reload(std::move(job));
}

std::optional<float> Server::Impl::scene_voxel(const std::string& scene) const {
  if (!localizer->has_scene(scene)) return std::nullopt;
  try {
    return localizer->scene_info(scene).voxel_size;
  } catch (const std::out_of_range&) {
    return std::nullopt;
  }
}

void Server::Impl::on_data_available(fdds::DataReader* reader) {
  fdds::SampleInfo info;
  if (reader == model_ready_reader) {
    msg::ModelReady ev;
    while (reader->take_next_sample(&ev, &info) == ReturnCode_t::RETCODE_OK)
      if (info.valid_data) on_model_ready(ev);
    return;
  }
  if (reader == hint_reader) {
    msg::MotionHint hint;
    while (reader->take_next_sample(&hint, &info) == ReturnCode_t::RETCODE_OK)
      if (info.valid_data) on_motion_hint(hint);
    return;
  }
  msg::ScanRequest req;
  while (reader->take_next_sample(&req, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    try {
      intake(req);
    } catch (const std::exception& e) {  // e.g. bad_alloc: this request is lost, the reader lives on
      spdlog::error("request {}/{} dropped at intake: {}", req.robot_id().substr(0, opt.limits.max_robot_id),
                    req.request_id(), e.what());
      stats.record(msg::STATUS_INTERNAL, 0);
      req = msg::ScanRequest();
    }
  }
}

// The DDS receive thread: the hint is checked here and waits in the track table for its scan.
void Server::Impl::on_motion_hint(const msg::MotionHint& hint) {
  const std::string& robot = hint.robot_id();
  // As for requests: ids the server would refuse, and ROS 2 robots' ids, get no track.
  if (robot.empty() || robot.size() > opt.limits.max_robot_id || robot.rfind(kRos2RobotPrefix, 0) == 0) {
    spdlog::debug("motion hint of robot id '{}' ignored", robot.substr(0, opt.limits.max_robot_id));
    return;
  }
  tracks.add_hint(robot, hint.request_id(), dds::motion_from_hint(hint), Clock::now());
}

// Runs on the DDS receive thread: only cheap checks here; compute happens in the workers.
void Server::Impl::intake(msg::ScanRequest& req, bool from_ros2) {
  const auto received = Clock::now();
  // Addressed to another server (client-side server choice): not ours to answer or count.
  if (!req.target_server().empty() && req.target_server() != opt.server_id) return;
  if (!from_ros2 && req.robot_id().rfind(kRos2RobotPrefix, 0) == 0) {
    reply_now(req, msg::STATUS_BAD_INPUT,
              std::string("robot ids starting with '") + kRos2RobotPrefix + "' are reserved for ROS 2 robots", received,
              /*native_only=*/true);
    return;
  }
  if (!accepting) {
    reply_now(req, msg::STATUS_OVERLOADED, "server shutting down", received);
    return;
  }
  // Validation first: only requests that passed it (robot id length included) are remembered.
  if (auto err = dds::validate_scan_request(req, opt.limits, [this](const std::string& s) { return scene_voxel(s); })) {
    spdlog::debug("request {}/{} rejected: {}", req.robot_id().substr(0, opt.limits.max_robot_id), req.request_id(),
                  err->message);
    reply_now(req, err->status, err->message, received);
    return;
  }
  if (duplicates.seen(req.robot_id(), req.request_id())) {
    reply_now(req, msg::STATUS_DUPLICATE, "request id " + std::to_string(req.request_id()) + " already received",
              received);
    return;
  }
  Job job{std::move(req), received};
  req = msg::ScanRequest();  // moved-from: reset for the next take
  enqueue(job);
}

void Server::Impl::enqueue(Job& job) {
  const std::string robot = job.request.robot_id();
  auto pushed = queue.try_push(robot, job);
  const std::string cap = std::to_string(queue.capacity());
  switch (pushed.outcome) {
    case FairQueue<Job>::PushResult::kQueued:
      if (pushed.displaced)
        reply_now(pushed.displaced->request, msg::STATUS_OVERLOADED,
                  "queue full (" + cap +
                      " requests): this robot held more than its fair share, room was "
                      "made for another robot",
                  pushed.displaced->received);
      return;
    case FairQueue<Job>::PushResult::kOverShare:
      reply_now(job.request, msg::STATUS_OVERLOADED,
                pushed.share >= queue.capacity() ? "queue full (" + cap + " requests)"
                                                 : "over fair share: " + std::to_string(pushed.held) +
                                                       " requests of this robot queued, its "
                                                       "share of the " +
                                                       cap + "-request queue is " + std::to_string(pushed.share),
                job.received);
      return;
    case FairQueue<Job>::PushResult::kFull:
      reply_now(job.request, msg::STATUS_OVERLOADED, "queue full (" + cap + " requests, no robot over its share)",
                job.received);
      return;
    case FairQueue<Job>::PushResult::kClosed:
      reply_now(job.request, msg::STATUS_OVERLOADED, "server shutting down", job.received);
      return;
  }
}

void Server::Impl::reply_now(const msg::ScanRequest& req, msg::ReplyStatus status, const std::string& message,
                             Clock::time_point received, bool native_only) {
  msg::PoseReply rep;
  rep.robot_id(req.robot_id());
  rep.request_id(req.request_id());
  rep.scene(req.scene().substr(0, opt.limits.max_scene_name));
  rep.stamp(req.stamp());
  rep.status(status);
  rep.message(message);
  rep.orientation({0, 0, 0, 1});
  send_reply(rep, received, native_only);
}

void Server::Impl::send_reply(msg::PoseReply& rep, Clock::time_point received, bool native_only) {
  rep.server_id(opt.server_id);
  rep.timings().total_ms(static_cast<float>(ms_since(received)));
  if (!native_only && ros2 && ros2->answer(rep)) {
    stats.record(rep.status(), ms_since(received));
    return;
  }
  if (!reply_writer->write(&rep)) spdlog::warn("reply {}/{} could not be written", rep.robot_id(), rep.request_id());
  stats.record(rep.status(), ms_since(received));
}

void Server::Impl::worker_loop() {
  for (;;) {
    std::vector<Job> batch = queue.pop_batch(opt.max_batch, std::chrono::milliseconds(200));
    if (batch.empty()) {
      if (queue.closed()) return;
      continue;
    }
    // Whatever escapes process() (an allocation failure while answering) must not end the
    // worker: what is left of the batch is answered internal.
    try {
      process(batch);
    } catch (const std::exception& e) {
      for (Job& job : batch)
        if (!job.answered) answer_internal(job, std::string("server fault: ") + e.what());
    } catch (...) {
      for (Job& job : batch)
        if (!job.answered) answer_internal(job, "server fault: unknown exception");
    }
  }
}

void Server::Impl::answer_internal(Job& job, const std::string& why) noexcept {
  job.answered = true;
  try {
    spdlog::error("request {}/{}: {}", job.request.robot_id(), job.request.request_id(), why);
    reply_now(job.request, msg::STATUS_INTERNAL, why, job.received);
  } catch (...) {
    // The reply could not be built or written either: the robot times out, the count stays right.
    stats.record(msg::STATUS_INTERNAL, ms_since(job.received));
  }
}

// A batch in rounds: a tracked robot's requests go one per round (each predicts from the track
// the one before left); process_round() defers the others to the next round.
void Server::Impl::process(std::vector<Job>& batch) {
  const auto start = Clock::now();
  std::vector<Job*> round;
  for (Job& job : batch) round.push_back(&job);
  while (!round.empty()) round = process_round(round, start);
}

std::vector<Job*> Server::Impl::process_round(const std::vector<Job*>& round, Clock::time_point start) {
  std::vector<PointCloud> clouds;
  clouds.reserve(round.size());  // queries point into it
  std::vector<LocalizeQuery> queries;
  std::vector<Job*> jobs;
  // Tracks are held in robot-id order (a round has one request per tracked robot), so workers
  // that hold several never wait on each other in a cycle.
  std::vector<Job*> ordered = round;
  std::sort(ordered.begin(), ordered.end(),
            [](const Job* a, const Job* b) { return a->request.robot_id() < b->request.robot_id(); });
  std::map<const Job*, TrackTable::Step> steps;
  std::map<const Job*, double> track_ms;
  std::set<std::string> tracked_robots;  // a second request of one of them waits for the next round
  std::vector<Job*> later;
  for (Job* job : ordered) {
    if (tracked_robots.count(job->request.robot_id())) {
      later.push_back(job);
      continue;
    }
    const auto t0 = Clock::now();
    TrackTable::Step step = tracks.begin(job->request.robot_id(), job->request.request_id(), job->request.scene(), t0);
    if (!step.tracked) {
      if (tracks.knows(job->request.robot_id()))
        spdlog::debug("request {}/{}: no motion hint within {} s, served alone", job->request.robot_id(),
                      job->request.request_id(), opt.tracks.hint_wait_s);
      continue;
    }
    if (!step.error.empty()) {  // a hint the server cannot use: the request is refused, as a bad scan is
      send_track_reply(*job, step, nullptr, 0, ms_since(t0));
      reply_now(job->request, msg::STATUS_BAD_INPUT, step.error, job->received);
      job->answered = true;
      continue;
    }
    track_ms[job] = ms_since(t0);
    tracked_robots.insert(job->request.robot_id());
    steps.emplace(job, std::move(step));
  }
  // A track step that ends without a scan pose (the scan failed): the track coasts on the motion.
  const auto coast = [&](const Job* job) {
    if (auto it = steps.find(job); it != steps.end()) tracks.finish(it->second, std::nullopt, Clock::now());
  };
  const std::set<const Job*> deferred(later.begin(), later.end());
  for (Job* job : round) {
    if (job->answered || deferred.count(job)) continue;
    try {
      clouds.push_back(dds::scan_request_to_cloud(job->request));
    } catch (const std::exception& e) {
      coast(job);
      answer_internal(*job, std::string("scan conversion failed: ") + e.what());
      continue;
    }
    LocalizeQuery q{job->request.scene(), &clouds.back()};
    if (auto it = steps.find(job); it != steps.end() && it->second.prior) q.prior = &*it->second.prior;
    queries.push_back(q);
    jobs.push_back(job);
  }
  if (jobs.empty()) return later;
  std::vector<LocalizeResult> results;
  std::string failure;
  try {
    results = localizer->localize(queries);
    if (results.size() != jobs.size())
      failure = "localizer returned " + std::to_string(results.size()) + " results for " + std::to_string(jobs.size()) +
                " queries";
  } catch (const std::exception& e) {
    failure = e.what();
  } catch (...) {
    failure = "unknown exception";
  }
  if (!failure.empty()) {
    for (Job* job : jobs) {
      coast(job);
      answer_internal(*job, "localization failed: " + failure);
    }
    return later;
  }
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    try {
      if (auto it = steps.find(jobs[i]); it != steps.end()) {
        const LocalizeResult& r = results[i];
        std::optional<ScanPose> scan;
        if (r.ok && r.solve.valid) scan = ScanPose{r.solve.T_world_lidar, r.solve.covariance};
        const auto t0 = Clock::now();
        const TrackUpdate u = tracks.finish(it->second, scan, t0);
        // Written before the PoseReply, so a client has the track when its reply resolves.
        send_track_reply(*jobs[i], it->second, &u, static_cast<uint32_t>(std::max(0, r.num_prior_kept)),
                         track_ms[jobs[i]] + ms_since(t0));
      }
      msg::PoseReply rep = reply_for(*jobs[i], results[i], start);
      send_reply(rep, jobs[i]->received);
      jobs[i]->answered = true;
    } catch (const std::exception& e) {
      answer_internal(*jobs[i], std::string("reply failed: ") + e.what());
    }
  }
  return later;
}

void Server::Impl::send_track_reply(const Job& job, const TrackTable::Step& step, const TrackUpdate* update,
                                    uint32_t prior_kept, double ms) {
  if (!track_writer && !ros2) return;
  msg::TrackReply rep;
  rep.robot_id(job.request.robot_id());
  rep.request_id(job.request.request_id());
  rep.server_id(opt.server_id);
  rep.stamp(job.request.stamp());
  if (update) {
    dds::fill_track_reply(*update, rep);
  } else {
    rep.state(msg::TRACK_BAD_HINT);
    rep.message(step.error);
    rep.orientation({0, 0, 0, 1});
  }
  rep.motion_used(step.motion_used);
  rep.num_prior_kept(prior_kept);
  rep.track_ms(static_cast<float>(ms));
  if (ros2 && ros2->answer_track(rep)) return;  // a ROS 2 robot's: its tracked pose topic
  if (!track_writer) return;
  if (!track_writer->write(&rep))
    spdlog::warn("track reply {}/{} could not be written", rep.robot_id(), rep.request_id());
}

namespace {
void drop_version(std::vector<std::pair<std::string, SceneGate>>& versions, const std::string& version) {
  versions.erase(std::remove_if(versions.begin(), versions.end(), [&](const auto& v) { return v.first == version; }),
                 versions.end());
}
}  // namespace

void Server::Impl::set_gate(const std::string& scene, const std::string& version, const SceneGate& gate) {
  std::lock_guard<std::mutex> lock(gate_mutex);
  auto& versions = gates[scene];
  drop_version(versions, version);
  versions.emplace_back(version, gate);
  if (versions.size() > 3) versions.erase(versions.begin());
}

void Server::Impl::forget_gate(const std::string& scene, const std::string& version) {
  std::lock_guard<std::mutex> lock(gate_mutex);
  if (const auto it = gates.find(scene); it != gates.end()) drop_version(it->second, version);
}

SceneGate Server::Impl::gate_for(const std::string& scene, const std::string& version) const {
  {
    std::lock_guard<std::mutex> lock(gate_mutex);
    if (const auto it = gates.find(scene); it != gates.end())
      for (const auto& [v, gate] : it->second)
        if (v == version) return gate;
  }
  return choose_gate(opt, std::nullopt);
}

msg::PoseReply Server::Impl::reply_for(const Job& job, const LocalizeResult& r, Clock::time_point start) const {
  const msg::ScanRequest& req = job.request;
  msg::PoseReply rep;
  rep.robot_id(req.robot_id());
  rep.request_id(req.request_id());
  rep.stamp(req.stamp());
  dds::result_to_reply(r, rep);
  if (rep.scene().empty()) rep.scene(req.scene());
  rep.timings().queue_ms(static_cast<float>(std::chrono::duration<double, std::milli>(start - job.received).count()));
  switch (r.status) {
    case LocalizeStatus::kOk:
      // The scene's gate: its bundle's calibrated one unless the operator gave thresholds.
      if (const SceneGate gate = gate_for(r.scene, r.model_version);
          !gate_passes(gate, r.solve.num_inliers, r.solve.inlier_ratio)) {
        rep.status(msg::STATUS_LOW_CONFIDENCE);
        rep.message(std::to_string(r.solve.num_inliers) + " inliers, ratio " + std::to_string(r.solve.inlier_ratio) +
                    " (thresholds " + std::to_string(gate.min_inliers) + ", " + std::to_string(gate.min_inlier_ratio) +
                    ")");
      } else {
        rep.status(msg::STATUS_OK);
      }
      break;
    case LocalizeStatus::kNoPose:
      rep.status(msg::STATUS_LOW_CONFIDENCE);
      rep.message(kNoPoseMessage + r.solve.reason);
      break;
    case LocalizeStatus::kBadInput:  // e.g. too few voxels
      rep.status(msg::STATUS_BAD_INPUT);
      rep.message(r.error);
      break;
    case LocalizeStatus::kUnknownScene:  // validated as loaded; cannot happen while scenes only swap
      rep.status(msg::STATUS_UNKNOWN_SCENE);
      rep.message(r.error);
      break;
    case LocalizeStatus::kInternal:  // the pipeline failed, not the scan
      spdlog::error("request {}/{}: localization failed: {}", req.robot_id(), req.request_id(), r.error);
      rep.status(msg::STATUS_INTERNAL);
      rep.message("localization failed: " + r.error);
      break;
  }
  return rep;
}

void Server::Impl::heartbeat_loop() {
  const auto period = std::chrono::duration<double>(opt.heartbeat_s);
  auto next = Clock::now();
  while (running) {
    next += std::chrono::duration_cast<Clock::duration>(period);
    // Short sleeps so stop() is never held up by a long period.
    while (running && Clock::now() < next) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (!running) break;
    publish_status();
  }
}

void Server::Impl::publish_status() {
  msg::ServerStatus st;
  st.server_id(opt.server_id);
  st.seq(heartbeat_seq++);
  set_stamp(st.stamp());
  for (const SceneInfo& info : localizer->scenes()) {
    msg::SceneEntry e;
    e.scene(info.scene);
    e.version(info.version);
    e.profile(info.profile);
    e.voxel_size(info.voxel_size);
    st.scenes().push_back(e);
  }
  st.queue_depth(static_cast<uint32_t>(queue.size()));
  st.queue_capacity(static_cast<uint32_t>(queue.capacity()));
  st.workers(static_cast<uint32_t>(opt.workers));
  st.max_points(opt.limits.max_points);
  st.max_batch(static_cast<uint32_t>(opt.max_batch));
  StatsSnapshot snap = stats.snapshot();
  st.requests_per_s(snap.requests_per_s);
  st.requests_total(snap.requests_total);
  st.errors_total(snap.errors_total);
  st.overloaded_total(snap.overloaded_total);
  st.latency_p50_ms(snap.latency_p50_ms);
  st.latency_p99_ms(snap.latency_p99_ms);
  st.reloads_total(reloads_total.load());
  st.reload_failures(reload_failures.load());
  {
    std::lock_guard<std::mutex> lock(error_mutex);
    st.last_reload_error(last_reload_error);
  }
  status_writer->write(&st);
}

}  // namespace reloc::server
