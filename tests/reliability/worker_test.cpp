// An in-process reloc::server::Server over DDS: a worker whose localization throws (or reports an
// internal failure) answers that request internal, counts it and serves the next one; a robot that
// floods the queue gets overloaded replies while another robot keeps being served.
#include <gtest/gtest.h>

#include <atomic>
#include <new>

#include "rel_util.hpp"
#include "reloc/server/server.hpp"

using namespace reloc;
using namespace reloc::test;

namespace {

// The injected fault. No real input makes the shipped localizer throw (it checks its input and
// reports backbone and scene-model failures in its results), so this decorator over the real one
// throws std::bad_alloc, or reports every query of the call as an internal failure, for the next
// calls the test arms. Everything else is the real localizer.
class FaultyLocalizer final : public Localizer {
 public:
  explicit FaultyLocalizer(std::shared_ptr<Localizer> real) : real_(std::move(real)) {}
  mutable std::atomic<int> throw_next{0}, fail_next{0};

  SceneInfo load_scene(const std::string& path) override { return real_->load_scene(path); }
  bool has_scene(const std::string& scene) const override { return real_->has_scene(scene); }
  SceneInfo scene_info(const std::string& scene) const override { return real_->scene_info(scene); }
  std::vector<SceneInfo> scenes() const override { return real_->scenes(); }
  std::size_t backbone_bytes() const override { return real_->backbone_bytes(); }
  std::vector<LocalizeResult> localize(const std::vector<LocalizeQuery>& batch, bool keep) const override {
    if (take(throw_next)) throw std::bad_alloc();
    std::vector<LocalizeResult> out = real_->localize(batch, keep);
    if (take(fail_next))
      for (LocalizeResult& r : out) {
        r.status = LocalizeStatus::kInternal;
        r.ok = false;
        r.error = "backbone: injected fault";
      }
    return out;
  }

 private:
  static bool take(std::atomic<int>& armed) {
    int n = armed.load();
    while (n > 0 && !armed.compare_exchange_weak(n, n - 1)) {
    }
    return n > 0;
  }
  std::shared_ptr<Localizer> real_;
};

std::shared_ptr<Localizer> real_localizer() {
  LocalizerOptions o;
  o.threads = 1;  // a shared 2-core machine
  return Localizer::open(bundles().backbone.string(), o);
}

server::ServerOptions options(int domain, std::size_t queue) {
  server::ServerOptions o;
  o.dds.domain = domain;
  o.server_id = "worker_server";
  o.backbone_path = bundles().backbone.string();
  o.scene_bundles = {bundles().scene.string()};
  o.workers = 1;
  o.queue_capacity = queue;
  o.max_batch = 1;
  o.heartbeat_s = 0.2;
  return o;
}

msg::ScanRequest scan_request(int points) {
  msg::ScanRequest r;
  r.scene("town");
  r.frame_id("lidar");
  reloc::dds::fill_scan_points(synthetic_scan(points), 0.25f, false, r);
  return r;
}

bool answered(msg::ReplyStatus s) { return s == msg::STATUS_OK || s == msg::STATUS_LOW_CONFIDENCE; }

}  // namespace

TEST(Worker, SurvivesALocalizerThatThrowsAndAnswersInternal) {
  const int domain = test_domain();
  auto faulty = std::make_shared<FaultyLocalizer>(real_localizer());
  server::Server srv(options(domain, 8), faulty);
  srv.start();
  reloc::dds::DdsConfig cfg;
  cfg.domain = domain;
  RawRobot robot(cfg, "robot_worker");
  ASSERT_TRUE(robot.sync(30));
  const msg::ScanRequest scan = scan_request(20000);
  auto send = [&](uint64_t id) {
    msg::ScanRequest r = scan;
    r.request_id(id);
    EXPECT_TRUE(robot.write(r));
    return robot.replies(id, 1, 60);
  };

  faulty->throw_next = 1;
  auto thrown = send(1);
  ASSERT_EQ(thrown.size(), 1u) << "a throwing localization must still be answered, once";
  EXPECT_EQ(thrown[0].status(), msg::STATUS_INTERNAL) << reloc::dds::status_name(thrown[0].status());
  EXPECT_NE(thrown[0].message().find("localization failed: std::bad_alloc"), std::string::npos) << thrown[0].message();
  auto after_throw = send(2);
  ASSERT_EQ(after_throw.size(), 1u) << "the worker died with the exception";
  EXPECT_TRUE(answered(after_throw[0].status())) << after_throw[0].message();

  // A failure the localizer reports (not the scan's fault) is internal too, never bad_input.
  faulty->fail_next = 1;
  auto failed = send(3);
  ASSERT_EQ(failed.size(), 1u);
  EXPECT_EQ(failed[0].status(), msg::STATUS_INTERNAL) << reloc::dds::status_name(failed[0].status());
  EXPECT_NE(failed[0].message().find("backbone: injected fault"), std::string::npos) << failed[0].message();
  auto after_failure = send(4);
  ASSERT_EQ(after_failure.size(), 1u);
  EXPECT_TRUE(answered(after_failure[0].status())) << after_failure[0].message();

  EXPECT_EQ(srv.replies_with(msg::STATUS_INTERNAL), 2u);
  EXPECT_EQ(faulty->throw_next.load(), 0);
  EXPECT_EQ(faulty->fail_next.load(), 0);
  srv.stop();
}

TEST(Worker, FloodingRobotIsOverloadedWhileAnotherKeepsBeingServed) {
  const int domain = test_domain();
  constexpr std::size_t kQueue = 4, kFloodInFlight = 16;
  server::Server srv(options(domain, kQueue), real_localizer());
  srv.start();
  reloc::dds::DdsConfig cfg;
  cfg.domain = domain;
  RawRobot flooder(cfg, "robot_flood"), polite(cfg, "robot_polite");
  ASSERT_TRUE(flooder.sync(30));
  ASSERT_TRUE(polite.sync(30));

  // The flooder keeps 16 requests in flight: four times the whole queue, always over its share.
  std::atomic<bool> done{false};
  std::atomic<uint64_t> flood_sent{0};
  std::thread flood([&] {
    msg::ScanRequest r = scan_request(4000);
    while (!done) {
      const uint64_t sent = flood_sent;
      if (sent - flooder.received() >= kFloodInFlight) {
        flooder.wait_received(sent - kFloodInFlight + 1, 0.1);
        continue;
      }
      r.request_id(sent + 1);
      if (flooder.write(r)) ++flood_sent;
    }
  });
  // Once the flood fills the queue, the polite robot's requests, one at a time, all get answers.
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (flooder.statuses()[msg::STATUS_OVERLOADED] == 0 && std::chrono::steady_clock::now() < until)
    flooder.wait_received(flooder.received() + 1, 0.1);
  const msg::ScanRequest scan = scan_request(20000);
  for (uint64_t id = 1; id <= 5; ++id) {
    msg::ScanRequest r = scan;
    r.request_id(id);
    ASSERT_TRUE(polite.write(r));
    auto rep = polite.replies(id, 1, 60);
    ASSERT_EQ(rep.size(), 1u) << "polite request " << id;
    EXPECT_TRUE(answered(rep[0].status()))
        << "polite request " << id << ": " << reloc::dds::status_name(rep[0].status()) << " " << rep[0].message();
  }
  done = true;
  flood.join();
  ASSERT_TRUE(flooder.wait_received(flood_sent, 60)) << flooder.received() << " of " << flood_sent << " answered";
  auto flood_statuses = flooder.statuses();
  std::printf("flood: %llu sent, %zu overloaded, %zu answered\n", static_cast<unsigned long long>(flood_sent.load()),
              flood_statuses[msg::STATUS_OVERLOADED],
              flood_statuses[msg::STATUS_OK] + flood_statuses[msg::STATUS_LOW_CONFIDENCE]);
  EXPECT_GT(flood_statuses[msg::STATUS_OVERLOADED], 0u);
  EXPECT_GT(flood_statuses[msg::STATUS_OK] + flood_statuses[msg::STATUS_LOW_CONFIDENCE], 0u);
  EXPECT_EQ(polite.statuses()[msg::STATUS_OVERLOADED], 0u);
  EXPECT_EQ(srv.replies_with(msg::STATUS_OVERLOADED), flood_statuses[msg::STATUS_OVERLOADED]);
  srv.stop();
}
