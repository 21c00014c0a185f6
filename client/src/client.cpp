#include "reloc/client/client.hpp"

#include <LocalizationPubSubTypes.h>
#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <condition_variable>
#include <map>
#include <mutex>
#include <random>
#include <stdexcept>
#include <thread>

#include "reloc/client/server_directory.hpp"
#include "reloc/core/elapsed.hpp"
#include "reloc/dds/convert.hpp"
#include "reloc/dds/motion.hpp"

namespace reloc::client {

namespace fdds = eprosima::fastdds::dds;
using Clock = std::chrono::steady_clock;

namespace {

bool valid_robot_id(const std::string& id) {
  if (id.empty() || id.size() > 64) return false;
  for (char c : id)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.')) return false;
  return true;
}

}  // namespace

struct Client::Impl : fdds::DataReaderListener, fdds::DataWriterListener {
  struct Pending {
    // Shared so a (re-)send can write it without holding the mutex: intra-process delivery is
    // synchronous and the reply callback takes the mutex on the writer's thread.
    std::shared_ptr<const msg::ScanRequest> request;
    std::promise<ClientResult> promise;
    Clock::time_point first_sent, last_sent;
    int attempts = 0;
    std::string target;  // server the request is addressed to (empty: any)
    std::shared_ptr<const msg::MotionHint> hint;  // tracked: written before each send
    std::optional<msg::TrackReply> track;  // arrived before the PoseReply (the usual order)
    std::optional<ClientResult> replied;  // the PoseReply, waiting for the TrackReply
    Clock::time_point replied_at;
  };

  ClientOptions opt;
  std::unique_ptr<dds::Participant> participant;
  fdds::DataWriter* writer = nullptr;
  fdds::DataReader* reply_reader = nullptr;
  fdds::DataReader* status_reader = nullptr;
  // Tracking's topics. Made at the start, so discovery has matched them both ways by the first
  // tracked request (a TrackReply is VOLATILE: one written before the server knew this reader is
  // lost); optional, so permissions that predate them only turn tracking off.
  std::string tracking_error;  // why tracking is unavailable (empty: available)
  fdds::DataWriter* hint_writer = nullptr;
  fdds::DataReader* track_reader = nullptr;
  uint64_t last_tracked = 0;  // the previous tracked request's id (its motion's start)
  // Servers' TrackReply writers matched: with none (servers built before tracking), a tracked
  // request's PoseReply does not wait for a TrackReply that will not come.
  std::atomic<int> track_writers{0};
  bool filtered = false;

  mutable std::mutex mutex;
  std::condition_variable cv;
  std::map<uint64_t, Pending> pending;
  std::map<std::string, msg::ServerStatus> statuses;  // by server_id
  ServerDirectory directory{opt.server_timeout_s, opt.robot_id};  // live servers, for routing
  std::atomic<uint64_t> failovers{0};
  int matched_servers = 0;
  bool resend_all = false;
  bool stopping = false;
  std::random_device id_source;  // the OS's entropy (getrandom on Linux)
  std::atomic<uint64_t> foreign{0}, unmatched{0};
  std::thread timer;

  explicit Impl(ClientOptions o) : opt(std::move(o)) {
    if (!valid_robot_id(opt.robot_id))
      throw std::invalid_argument("robot id '" + opt.robot_id + "' must be 1-64 characters of [A-Za-z0-9_.-]");
    if (!(opt.timeout_s > 0)) throw std::invalid_argument("client timeout must be > 0");
    participant = std::make_unique<dds::Participant>(opt.dds, "reloc_client/" + opt.robot_id);
    auto* req_topic = participant->topic<msg::ScanRequestPubSubType>(dds::kScanRequestTopic);
    auto* rep_topic = participant->topic<msg::PoseReplyPubSubType>(dds::kPoseReplyTopic);
    auto* st_topic = participant->topic<msg::ServerStatusPubSubType>(dds::kServerStatusTopic);
    writer = participant->writer(req_topic, dds::kRequestWriterQos, this);
    fdds::TopicDescription* rep_desc = participant->filtered_topic(
        rep_topic, std::string(dds::kPoseReplyTopic) + "/" + opt.robot_id, "robot_id = %0", {"'" + opt.robot_id + "'"});
    filtered = rep_desc != nullptr;
    if (!filtered) {
      spdlog::warn("content filter on robot_id unavailable; filtering replies in the reader");
      rep_desc = rep_topic;
    }
    reply_reader = participant->reader(rep_desc, dds::kReplyReaderQos, this);
    status_reader = participant->reader(st_topic, dds::kStatusReaderQos, this);
    start_tracking();
    timer = std::thread([this] { timer_loop(); });
  }

  ~Impl() override {
    {
      std::lock_guard<std::mutex> lock(mutex);
      stopping = true;
    }
    cv.notify_all();
    if (timer.joinable()) timer.join();
    participant->shutdown();
    ClientResult r;
    r.status = "cancelled";
    for (auto& [id, p] : pending) {
      if (p.replied) {  // answered, its TrackReply still awaited: the answer stands
        p.promise.set_value(std::move(*p.replied));
        continue;
      }
      r.request_id = id;
      p.promise.set_value(r);
    }
  }

  // With the mutex held. 64 random bits: another robot cannot guess the next id (to pre-empt it
  // or exhaust the server's memory of it), and ids stay unique across client restarts (a server
  // remembers answered ids per robot) without a clock.
  uint64_t fresh_request_id() {
    for (;;) {
      const uint64_t id = (static_cast<uint64_t>(id_source()) << 32) ^ id_source();
      if (id != 0 && pending.count(id) == 0) return id;
    }
  }

  // The hint writer and the TrackReply reader (filtered on robot_id, as replies are).
  void start_tracking() {
    try {
      auto* hint_topic = participant->topic<msg::MotionHintPubSubType>(dds::kMotionHintTopic);
      auto* track_topic = participant->topic<msg::TrackReplyPubSubType>(dds::kTrackReplyTopic);
      fdds::TopicDescription* desc =
          participant->filtered_topic(track_topic, std::string(dds::kTrackReplyTopic) + "/" + opt.robot_id,
                                      "robot_id = %0", {"'" + opt.robot_id + "'"});
      track_reader = participant->reader(desc ? desc : track_topic, dds::kReplyReaderQos, this);
      hint_writer = participant->writer(hint_topic, dds::kRequestWriterQos);
    } catch (const std::exception& e) {
      tracking_error = e.what();
      spdlog::warn("tracking unavailable (tracked requests will be refused here): {}", tracking_error);
    }
  }

  // Without the mutex held (see Pending::request).
  void write(const std::shared_ptr<const msg::ScanRequest>& req, const std::shared_ptr<const msg::MotionHint>& hint) {
    // The hint first: the server looks for it when the scan is localized.
    if (hint && !hint_writer->write(const_cast<msg::MotionHint*>(hint.get())))
      spdlog::warn("motion hint {} not written (DDS write failed)", hint->request_id());
    if (!writer->write(const_cast<msg::ScanRequest*>(req.get())))
      spdlog::warn("request {} not written (DDS write failed); will retry", req->request_id());
  }

  struct TrackInput {
    std::optional<OdometryStep> motion;
    std::optional<ScanPose> initial_pose;
  };

  std::future<ClientResult> send(msg::ScanRequest req, const TrackInput* track = nullptr) {
    if (track && !hint_writer) throw std::runtime_error("tracking unavailable: " + tracking_error);
    std::shared_ptr<const msg::ScanRequest> shared;
    std::shared_ptr<const msg::MotionHint> hint;
    std::future<ClientResult> fut;
    {
      std::lock_guard<std::mutex> lock(mutex);
      req.robot_id(opt.robot_id);
      req.request_id(fresh_request_id());
      if (track) {
        auto h = std::make_shared<msg::MotionHint>();
        h->robot_id(opt.robot_id);
        h->request_id(req.request_id());
        // Motion is relative to the previous tracked request; a first one has nothing to chain to.
        dds::fill_motion_hint(last_tracked, last_tracked != 0 ? track->motion : std::nullopt, track->initial_pose, *h);
        last_tracked = req.request_id();
        hint = std::move(h);
      }
      if (req.target_server().empty()) req.target_server(directory.choose(req.scene(), Clock::now()));
      const uint64_t id = req.request_id();
      Pending& p = pending[id];
      p.target = req.target_server();
      p.request = shared = std::make_shared<const msg::ScanRequest>(std::move(req));
      p.first_sent = p.last_sent = Clock::now();
      p.attempts = 1;
      p.hint = hint;
      fut = p.promise.get_future();
    }
    write(shared, hint);
    return fut;
  }

  void timer_loop() {
    std::unique_lock<std::mutex> lock(mutex);
    // (first sent, request): re-sent oldest first (ids are random, so the map's order is not age).
    struct Resend {
      Clock::time_point first_sent;
      std::shared_ptr<const msg::ScanRequest> request;
      std::shared_ptr<const msg::MotionHint> hint;
    };
    std::vector<Resend> resend;
    while (!stopping) {
      cv.wait_for(lock, std::chrono::milliseconds(20));
      if (stopping) break;
      resend.clear();
      const auto now = Clock::now();
      const bool all = resend_all;
      resend_all = false;
      for (auto it = pending.begin(); it != pending.end();) {
        Pending& p = it->second;
        if (p.replied) {  // answered; its TrackReply did not come within the grace period
          if (ms_between(p.replied_at, now) > opt.track_grace_s * 1e3) {
            p.promise.set_value(std::move(*p.replied));
            it = pending.erase(it);
          } else {
            ++it;
          }
          continue;
        }
        if (ms_between(p.first_sent, now) > opt.timeout_s * 1e3) {
          ClientResult r;
          r.status = "timeout";
          r.request_id = it->first;
          r.robot_id = opt.robot_id;
          r.attempts = p.attempts;
          r.latency_ms = ms_between(p.first_sent, now);
          r.message = "no reply within " + std::to_string(opt.timeout_s) + " s";
          p.promise.set_value(std::move(r));
          it = pending.erase(it);
          continue;
        }
        if (retarget(it->first, p, now)) {
          resend.push_back({p.first_sent, p.request, p.hint});
          ++it;
          continue;
        }
        // A newly matched server (a restart) never saw what was written before it matched: that
        // delivery is not a retry, so max_retries does not limit it.
        const bool retry_due = opt.retry_interval_s > 0 && ms_between(p.last_sent, now) > opt.retry_interval_s * 1e3 &&
                               p.attempts <= opt.max_retries;
        if (all || retry_due) {
          spdlog::debug("re-sending request {} (attempt {})", it->first, p.attempts + 1);
          p.last_sent = now;
          ++p.attempts;
          resend.push_back({p.first_sent, p.request, p.hint});
        }
        ++it;
      }
      if (!resend.empty()) {
        lock.unlock();
        std::stable_sort(resend.begin(), resend.end(),
                         [](const Resend& a, const Resend& b) { return a.first_sent < b.first_sent; });
        for (const auto& r : resend) write(r.request, r.hint);
        lock.lock();
      }
    }
  }

  // Failover (under the mutex): the request's server is gone or no longer serves the scene, or it
  // went out untargeted and a server now serves the scene: re-address it and send it now.
  bool retarget(uint64_t id, Pending& p, Clock::time_point now) {
    const std::string& scene = p.request->scene();
    if (!p.target.empty() && directory.usable(p.target, scene, now)) return false;
    std::string next = directory.choose(scene, now);
    if (next == p.target) return false;
    spdlog::info("request {}: addressed to server '{}' (was '{}': {})", id, next, p.target,
                 p.target.empty() ? "untargeted" : "gone");
    auto copy = std::make_shared<msg::ScanRequest>(*p.request);
    copy->target_server(next);
    p.request = std::move(copy);
    if (!p.target.empty()) ++failovers;
    p.target = std::move(next);
    p.last_sent = now;
    ++p.attempts;
    return true;
  }

  void on_publication_matched(fdds::DataWriter*, const fdds::PublicationMatchedStatus& s) override {
    std::lock_guard<std::mutex> lock(mutex);
    matched_servers = s.current_count;
    // A new server (e.g. a restart) never saw requests written before it matched.
    if (s.current_count_change > 0 && !pending.empty()) resend_all = true;
    cv.notify_all();
  }

  void on_subscription_matched(fdds::DataReader* reader, const fdds::SubscriptionMatchedStatus& s) override {
    // By topic name: this may run inside reader() before track_reader is assigned.
    const std::string name = reader->get_topicdescription()->get_name();
    if (name.rfind(dds::kTrackReplyTopic, 0) == 0) track_writers = s.current_count;
  }

  void on_data_available(fdds::DataReader* reader) override {
    fdds::SampleInfo info;
    if (reader == status_reader) {
      msg::ServerStatus st;
      while (reader->take_next_sample(&st, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
        std::lock_guard<std::mutex> lock(mutex);
        if (!info.valid_data) {  // writer gone (clean stop, or lease expired): fail over now
          directory.writer_lost(info.instance_handle);
          continue;
        }
        statuses[st.server_id()] = st;
        directory.update(st, info.instance_handle, Clock::now());
        cv.notify_all();
      }
      return;
    }
    if (reader == track_reader) {
      msg::TrackReply tr;
      while (reader->take_next_sample(&tr, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        if (tr.robot_id() != opt.robot_id) {
          ++foreign;
          continue;
        }
        std::lock_guard<std::mutex> lock(mutex);
        auto it = pending.find(tr.request_id());
        if (it == pending.end() || !it->second.hint) {
          ++unmatched;
          continue;
        }
        if (it->second.replied) {  // the PoseReply came first: complete now
          ClientResult r = std::move(*it->second.replied);
          r.track = std::move(tr);
          it->second.promise.set_value(std::move(r));
          pending.erase(it);
        } else {
          it->second.track = std::move(tr);
        }
      }
      return;
    }
    msg::PoseReply rep;
    while (reader->take_next_sample(&rep, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      if (rep.robot_id() != opt.robot_id) {
        ++foreign;  // only possible without the content filter; never delivered to the caller
        continue;
      }
      std::lock_guard<std::mutex> lock(mutex);
      auto it = pending.find(rep.request_id());
      if (it == pending.end()) {
        ++unmatched;
        continue;
      }
      // A re-sent request the server already holds: the real reply is still coming.
      if (rep.status() == msg::STATUS_DUPLICATE && it->second.attempts > 1) continue;
      if (it->second.replied) continue;  // answered already, waiting for its TrackReply
      ClientResult r;
      r.replied = true;
      r.code = rep.status();
      r.status = dds::status_name(rep.status());
      r.message = rep.message();
      r.request_id = rep.request_id();
      r.server_id = rep.server_id();
      r.robot_id = rep.robot_id();
      r.result = dds::reply_to_result(rep);
      r.attempts = it->second.attempts;
      r.latency_ms = ms_between(it->second.first_sent, Clock::now());
      r.track = std::move(it->second.track);
      // A localized tracked request also gets a TrackReply; give it the grace period to arrive.
      const bool localized = rep.status() == msg::STATUS_OK || rep.status() == msg::STATUS_LOW_CONFIDENCE;
      if (it->second.hint && !r.track && localized && opt.track_grace_s > 0 && track_writers > 0) {
        it->second.replied = std::move(r);
        it->second.replied_at = Clock::now();
        continue;
      }
      it->second.promise.set_value(std::move(r));
      pending.erase(it);
    }
  }
};

Client::Client(ClientOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {}
Client::~Client() = default;

bool Client::wait_for_server(double timeout_s) {
  const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeout_s));
  {
    std::unique_lock<std::mutex> lock(impl_->mutex);
    if (!impl_->cv.wait_until(lock, end, [&] { return impl_->matched_servers > 0; })) return false;
  }
  // Replies are VOLATILE: a reply written before the server's writer matched our reader is
  // lost, and a re-send would only get STATUS_DUPLICATE. So wait for the reply route as well.
  fdds::SubscriptionMatchedStatus st;
  while (Clock::now() < end) {
    if (impl_->reply_reader->get_subscription_matched_status(st) ==
            eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK &&
        st.current_count > 0)
      break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (st.current_count == 0) return false;
  // And the track route, for a while: a server without tracking never matches it.
  const auto track_end = std::min(end, Clock::now() + std::chrono::seconds(1));
  fdds::PublicationMatchedStatus hints;
  while (impl_->track_reader && Clock::now() < track_end) {
    impl_->hint_writer->get_publication_matched_status(hints);
    if (impl_->track_reader->get_subscription_matched_status(st) ==
            eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK &&
        st.current_count > 0 && hints.current_count > 0)
      break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

std::optional<SceneDeclaration> Client::wait_for_scene(const std::string& scene, double timeout_s) {
  std::unique_lock<std::mutex> lock(impl_->mutex);
  std::optional<SceneDeclaration> found;
  auto lookup = [&] {
    for (const auto& [sid, st] : impl_->statuses)
      for (const auto& e : st.scenes())
        if (e.scene() == scene) {
          found = SceneDeclaration{e.scene(), e.version(), sid, e.voxel_size(), st.max_points()};
          return true;
        }
    return false;
  };
  impl_->cv.wait_for(lock, std::chrono::duration<double>(timeout_s), lookup);
  return found;
}

std::optional<msg::ServerStatus> Client::latest_status() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  if (impl_->statuses.empty()) return std::nullopt;
  const msg::ServerStatus* best = nullptr;
  for (const auto& [sid, st] : impl_->statuses)
    if (!best || st.stamp().sec() > best->stamp().sec()) best = &st;
  return *best;
}

std::future<ClientResult> Client::localize(const PointCloud& scan, const std::string& scene, const ScanOptions& o) {
  msg::ScanRequest req;
  req.scene(scene);
  req.frame_id(o.frame_id);
  const double sec = std::floor(o.stamp);
  req.stamp().sec(static_cast<int32_t>(sec));
  req.stamp().nanosec(static_cast<uint32_t>((o.stamp - sec) * 1e9));
  float voxel = 0.f;
  if (!o.raw) {
    voxel = o.voxel_size;
    if (!(voxel > 0)) {
      auto decl = wait_for_scene(scene, 0.0);
      if (!decl)
        throw std::runtime_error("no server declares scene '" + scene + "' (wait_for_scene first, or send raw points)");
      voxel = decl->voxel_size;
    }
  }
  dds::fill_scan_points(scan, voxel, o.with_intensity, req);
  if (o.track || o.motion || o.initial_pose) {
    const Impl::TrackInput track{o.motion, o.initial_pose};
    return impl_->send(std::move(req), &track);
  }
  return impl_->send(std::move(req));
}

std::future<ClientResult> Client::send(msg::ScanRequest request) { return impl_->send(std::move(request)); }

const std::string& Client::robot_id() const { return impl_->opt.robot_id; }
uint64_t Client::foreign_replies() const { return impl_->foreign.load(); }
uint64_t Client::unmatched_replies() const { return impl_->unmatched.load(); }
bool Client::content_filtered() const { return impl_->filtered; }
uint64_t Client::failovers() const { return impl_->failovers.load(); }
std::vector<ServerEntry> Client::servers() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->directory.servers(Clock::now());
}

}  // namespace reloc::client
