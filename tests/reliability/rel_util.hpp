#pragma once
// Shared pieces of the reliability/security tests: a tiny model bundle, a reloc_server child
// process, a synthetic scan, the server's RSS, and a raw robot that sets its own request ids.
#include <LocalizationPubSubTypes.h>
#include <TrainingPubSubTypes.h>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include <condition_variable>
#include <map>
#include <mutex>
#include <optional>

#include "../dds/dds_test_util.hpp"
#include "reloc/dds/convert.hpp"
#include "reloc/dds/participant.hpp"
#include "reloc/io/sha256.hpp"

namespace reloc::test {

namespace fs = std::filesystem;

inline std::string bin(const std::string& rel) { return (fs::path(env_or("RELOC_BUILD_DIR", ".")) / rel).string(); }

// Bundles made once per test binary: backbone + scene "town" (tiny profile, random weights).
struct Bundles {
  fs::path dir, backbone, scene;
};
inline const Bundles& bundles() {
  static Bundles made = [] {
    Bundles b;
    b.dir = make_temp_dir("rel_models");
    Process p({bin("tools/model/reloc_model"), "init", "--profile", "tiny", "--out", (b.dir / "models").string(),
               "--scene", "town", "--seed", "1"},
              (b.dir / "init.log").string());
    if (p.wait(120) != 0) ADD_FAILURE() << "reloc_model init failed:\n" << p.log();
    b.backbone = b.dir / "models" / "backbone.safetensors";
    b.scene = b.dir / "models" / "town.safetensors";
    return b;
  }();
  return made;
}

inline std::vector<std::string> server_args(int domain, std::vector<std::string> extra = {}) {
  const Bundles& b = bundles();
  std::vector<std::string> a = {bin("server/reloc_server"),
                                "--backbone",
                                b.backbone.string(),
                                "--scene-bundle",
                                b.scene.string(),
                                "--domain",
                                std::to_string(domain),
                                "--server-id",
                                "rel_server",
                                "--heartbeat",
                                "0.2",
                                "--workers",
                                "1"};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

// Publishes one ModelReady event (as the trainer service does) and waits until it is acknowledged.
// sha256: what the event names as the bundle's content hash (default: the file's own).
inline void publish_model_ready(int domain, const std::string& scene, const std::string& version,
                                const std::string& path, const std::string& backbone,
                                std::optional<std::string> sha256 = std::nullopt) {
  dds::DdsConfig c;
  c.domain = domain;
  dds::Participant p(c, "test_trainer");
  auto* w = p.writer(p.topic<msg::ModelReadyPubSubType>(dds::kModelReadyTopic), dds::kEventWriterQos);
  eprosima::fastdds::dds::PublicationMatchedStatus st;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (w->get_publication_matched_status(st) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK &&
         st.current_count == 0 && std::chrono::steady_clock::now() < end)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  msg::ModelReady ev;
  ev.scene(scene);
  ev.version(version);
  ev.path(path);
  ev.backbone_path(backbone);
  ev.sha256(sha256 ? *sha256 : std::filesystem::exists(path) ? sha256_file_hex(path) : std::string());
  w->write(&ev);
  w->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0));
}

// A street-like scan in the LiDAR frame: ground, two facades, poles; deterministic.
inline PointCloud synthetic_scan(int n = 20000, unsigned seed = 7) {
  PointCloud c;
  c.xyz.reserve(static_cast<std::size_t>(n));
  unsigned s = seed;
  auto rnd = [&s] {
    s = s * 1664525u + 1013904223u;
    return (s >> 8) / float(1u << 24);
  };
  for (int i = 0; i < n; ++i) {
    const float u = rnd() * 60.f - 30.f, v = rnd();
    switch (i % 4) {
      case 0: c.xyz.emplace_back(u, rnd() * 20.f - 10.f, -1.8f); break;  // ground
      case 1: c.xyz.emplace_back(u, 8.f + 0.1f * v, -1.8f + rnd() * 8.f); break;  // facade
      case 2: c.xyz.emplace_back(u, -9.f - 0.1f * v, -1.8f + rnd() * 6.f); break;  // facade
      default: {  // poles
        const float x = std::floor(u / 7.f) * 7.f, a = rnd() * 6.2832f;
        c.xyz.emplace_back(x + 0.2f * std::cos(a), 5.f + 0.2f * std::sin(a), -1.8f + v * 4.f);
      }
    }
  }
  return c;
}

// VmRSS of a process in KiB (0 when unreadable).
inline long rss_kib(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return 0;
}

// A robot on raw DDS entities: requests go out exactly as built (ids included); replies for
// this robot are collected per request id. Ids from kProbeIds up are sync()'s probes.
class RawRobot : public eprosima::fastdds::dds::DataReaderListener {
 public:
  RawRobot(dds::DdsConfig cfg, const std::string& robot) : robot_(robot), part_(cfg, "raw/" + robot) {
    auto* wt = part_.topic<msg::ScanRequestPubSubType>(dds::kScanRequestTopic);
    auto* rt = part_.topic<msg::PoseReplyPubSubType>(dds::kPoseReplyTopic);
    writer_ = part_.writer(wt, dds::kRequestWriterQos);
    reader_ = part_.reader(rt, dds::kReplyReaderQos, this, eprosima::fastdds::dds::StatusMask::data_available());
  }
  ~RawRobot() override { part_.shutdown(); }

  bool wait_matched(double timeout_s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    eprosima::fastdds::dds::PublicationMatchedStatus pm;
    eprosima::fastdds::dds::SubscriptionMatchedStatus sm;
    while (std::chrono::steady_clock::now() < end) {
      writer_->get_publication_matched_status(pm);
      reader_->get_subscription_matched_status(sm);
      if (pm.current_count > 0 && sm.current_count > 0) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }
  static constexpr uint64_t kProbeIds = uint64_t{1} << 62;  // up to kProbeIds + 2^32
  static bool is_probe(uint64_t id) { return id >= kProbeIds && id - kProbeIds < (uint64_t{1} << 32); }
  // Matched both ways: discovery is not symmetric (this reader can know the server's reply writer
  // before that writer knows this reader, and a reply written then is lost), so matched statuses
  // alone do not prove a reply can arrive. A reply does: probes (empty scans, answered bad_input
  // at once and never remembered as request ids) go out until one is answered.
  bool sync(double timeout_s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    if (!wait_matched(timeout_s)) return false;
    for (uint64_t id = kProbeIds; std::chrono::steady_clock::now() < end; ++id) {
      msg::ScanRequest probe;
      probe.scene("town");
      probe.request_id(id);
      write(probe);
      std::unique_lock<std::mutex> lock(mutex_);
      if (cv_.wait_for(lock, std::chrono::milliseconds(250), [&] { return probes_answered_ > 0; })) return true;
    }
    return false;
  }
  bool write(msg::ScanRequest req) {
    req.robot_id(robot_);
    return writer_->write(&req);
  }
  // Waits until `count` replies for `id` arrived (then a short grace for extra ones).
  std::vector<msg::PoseReply> replies(uint64_t id, std::size_t count, double timeout_s) {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] { return got_[id].size() >= count; });
    // Grace for a reply too many (exactly-once checks); not a synchronization.
    cv_.wait_for(lock, std::chrono::milliseconds(50), [&] { return got_[id].size() > count; });
    return got_[id];
  }
  // Waits until `count` replies (probes not counted) arrived in all; false on timeout.
  bool wait_received(std::size_t count, double timeout_s) {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] { return received_ >= count; });
  }
  std::size_t received() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return received_;
  }
  // Replies per status, probes not counted.
  std::map<msg::ReplyStatus, std::size_t> statuses() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return statuses_;
  }
  // Replies for other robots that reached this reader.
  std::size_t foreign() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return foreign_;
  }

  void on_data_available(eprosima::fastdds::dds::DataReader* r) override {
    msg::PoseReply rep;
    eprosima::fastdds::dds::SampleInfo info;
    while (r->take_next_sample(&rep, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (rep.robot_id() != robot_) {
          ++foreign_;
        } else if (is_probe(rep.request_id())) {
          ++probes_answered_;
        } else {
          ++received_;
          ++statuses_[rep.status()];
          got_[rep.request_id()].push_back(rep);
        }
      }
      cv_.notify_all();
    }
  }

 private:
  std::string robot_;
  dds::Participant part_;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::map<uint64_t, std::vector<msg::PoseReply>> got_;
  std::map<msg::ReplyStatus, std::size_t> statuses_;
  std::size_t foreign_ = 0, received_ = 0, probes_answered_ = 0;
};

}  // namespace reloc::test
