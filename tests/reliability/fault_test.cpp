// Faults: the server SIGKILLed mid-stream and restarted. The client (not restarted) reports the
// requests that were in flight as timed out, every request resolves exactly once, and requests
// succeed again within 2 s of the new server being ready.
#include <gtest/gtest.h>

#include <deque>
#include <set>

#include "rel_util.hpp"
#include "reloc/client/client.hpp"

using namespace reloc;
using namespace reloc::test;
using Clock = std::chrono::steady_clock;

TEST(Faults, ServerKilledMidStreamClientTimesOutThenResumes) {
  const int domain = test_domain();
  const fs::path dir = make_temp_dir("fault_kill");
  auto server = std::make_unique<Process>(server_args(domain), (dir / "server1.log").string());
  ASSERT_TRUE(server->wait_for_log("ready", 90)) << server->log();
  client::ClientOptions o;
  o.dds.domain = domain;
  o.robot_id = "robot_fault";
  o.timeout_s = 1.5;
  o.retry_interval_s = 0;
  o.max_retries = 0;
  client::Client c(o);
  ASSERT_TRUE(c.wait_for_scene("town", 30));
  const PointCloud scan = synthetic_scan(8000);

  struct Sent {
    Clock::time_point at;
    std::future<client::ClientResult> fut;
  };
  std::deque<Sent> sent;
  std::vector<std::pair<Clock::time_point, client::ClientResult>> done;
  auto pump = [&](double seconds) {  // 10 Hz stream, collecting what resolved
    const auto end = Clock::now() + std::chrono::duration<double>(seconds);
    while (Clock::now() < end) {
      sent.push_back({Clock::now(), c.localize(scan, "town")});
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      while (!sent.empty() && sent.front().fut.wait_for(std::chrono::seconds(0)) == std::future_status::ready) {
        done.emplace_back(sent.front().at, sent.front().fut.get());
        sent.pop_front();
      }
    }
  };
  pump(2.0);
  const std::size_t before_kill = done.size() + sent.size();
  server->signal(SIGKILL);
  EXPECT_EQ(server->wait(10), 128 + SIGKILL);
  const auto killed_at = Clock::now();
  pump(2.5);  // nobody answers: these must time out, not hang
  server = std::make_unique<Process>(server_args(domain), (dir / "server2.log").string());
  ASSERT_TRUE(server->wait_for_log("ready", 90)) << server->log();
  const auto ready_at = Clock::now();
  pump(4.0);
  for (auto& s : sent) done.emplace_back(s.at, s.fut.get());  // every future resolves

  std::size_t timeouts_in_gap = 0, replied_before = 0;
  std::optional<double> resume_s;
  for (const auto& [at, r] : done) {
    EXPECT_TRUE(r.replied || r.status == "timeout") << r.status;
    if (r.replied) {
      EXPECT_TRUE(r.code == msg::STATUS_OK || r.code == msg::STATUS_LOW_CONFIDENCE) << r.message;
    }
    if (at < killed_at && r.replied) ++replied_before;
    if (at >= killed_at && at < ready_at) {
      EXPECT_EQ(r.status, "timeout") << "nobody could answer request " << r.request_id;
      timeouts_in_gap += r.status == "timeout";
    }
    if (at >= ready_at && r.replied && !resume_s)
      resume_s = std::chrono::duration<double>(at - ready_at).count() + r.latency_ms / 1e3;
  }
  EXPECT_GT(done.size(), before_kill);
  std::set<uint64_t> ids;
  for (const auto& d : done) EXPECT_TRUE(ids.insert(d.second.request_id).second) << "resolved twice";
  EXPECT_GT(replied_before, 0u);
  EXPECT_GT(timeouts_in_gap, 0u);
  ASSERT_TRUE(resume_s.has_value()) << "no reply after the restart\n" << server->log();
  std::printf("fault: %zu timed out while down, first reply %.2f s after the restarted server was ready\n",
              timeouts_in_gap, *resume_s);
  EXPECT_LT(*resume_s, 2.0);
  EXPECT_EQ(c.foreign_replies(), 0u);
}
