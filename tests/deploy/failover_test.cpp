// Client-side server choice and failover with two real reloc_server processes on loopback:
// the client replays a traversal, the server answering it is SIGKILLed mid-replay, and every
// request still gets exactly one answer, from the other server.
#include <gtest/gtest.h>

#include <csignal>
#include <deque>
#include <map>

#include "deploy_util.hpp"
#include "reloc/client/client.hpp"
#include "reloc/dds/convert.hpp"

namespace {

using namespace reloc::deploy_test;
using namespace std::chrono_literals;

TEST(Failover, KilledServerRequestsMoveToTheOther) {
  const World& w = world();
  ASSERT_FALSE(w.sequences.empty());
  const int domain = reloc::test::test_domain();
  const fs::path dir = reloc::test::make_temp_dir("failover");
  std::map<std::string, std::unique_ptr<Process>> servers;
  servers["srv_a"] = start_server(domain, "srv_a", dir / "srv_a.log");
  servers["srv_b"] = start_server(domain, "srv_b", dir / "srv_b.log");

  reloc::client::ClientOptions o;
  o.dds.domain = domain;
  o.dds.profile = "udp";
  o.robot_id = "robot_f";
  o.timeout_s = 40;  // far above the failover time: a timeout here is a lost request
  o.retry_interval_s = 0;  // no blind re-sends: only failover may re-send
  o.server_timeout_s = 1.0;  // 4 missed 0.25 s heartbeats
  reloc::client::Client client(o);
  const auto t0 = std::chrono::steady_clock::now();
  for (;;) {
    int alive = 0;
    for (const auto& s : client.servers()) alive += s.alive && !s.scenes.empty();
    if (alive == 2) break;
    ASSERT_LT(std::chrono::steady_clock::now() - t0, 60s) << "both servers' heartbeats not seen";
    std::this_thread::sleep_for(50ms);
  }
  ASSERT_TRUE(client.wait_for_scene("town", 10));
  ASSERT_TRUE(client.wait_for_server(10));

  const reloc::Sequence seq = reloc::load_dataset(w.data.string()).sequences.at(0);
  const std::size_t n = seq.size();
  ASSERT_GE(n, 6u);
  std::deque<std::pair<std::size_t, std::future<reloc::client::ClientResult>>> flight;
  std::vector<reloc::client::ClientResult> results(n);
  std::size_t done = 0, kill_index = n;
  std::string victim, survivor;
  std::chrono::steady_clock::time_point killed_at;
  auto finish_front = [&] {
    auto& f = flight.front();
    ASSERT_EQ(f.second.wait_for(60s), std::future_status::ready) << "request " << f.first << " never resolved";
    results[f.first] = f.second.get();
    flight.pop_front();
    ++done;
  };
  for (std::size_t i = 0; i < n; ++i) {
    while (flight.size() >= 3) finish_front();
    reloc::client::ScanOptions so;
    so.stamp = seq.times.at(i);
    flight.emplace_back(i, client.localize(seq.scan(i), "town", so));
    // Kill the server that answers this robot while three of its requests are in flight.
    if (victim.empty() && done >= 2 && flight.size() == 3) {
      victim = results[done - 1].server_id;
      ASSERT_TRUE(servers.count(victim)) << "reply from unknown server '" << victim << "'";
      survivor = victim == "srv_a" ? "srv_b" : "srv_a";
      servers[victim]->signal(SIGKILL);
      kill_index = i;
      killed_at = std::chrono::steady_clock::now();
      // Wall clock, to compare with the client's "addressed to server" log line.
      const auto ms =
          std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
              .count();
      std::printf("SIGKILL %s at unix %.3f s\n", victim.c_str(), static_cast<double>(ms) / 1e3);
    }
  }
  while (!flight.empty()) finish_front();
  const double replay_after_kill_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - killed_at).count();
  ASSERT_FALSE(victim.empty()) << "the replay never had three requests in flight";

  int timeouts = 0, from_survivor_after = 0, failed_over = 0;
  double worst_failover_ms = 0, other_ms = 0;
  int others = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const auto& r = results[i];
    if (!r.replied) {
      ++timeouts;
      ADD_FAILURE() << "request " << i << ": " << r.status << " " << r.message;
      continue;
    }
    EXPECT_TRUE(r.code == reloc::msg::STATUS_OK || r.code == reloc::msg::STATUS_LOW_CONFIDENCE)
        << i << ": " << r.status << " " << r.message;
    EXPECT_EQ(r.robot_id, "robot_f");
    // Sent after the kill: only the survivor can have answered.
    if (i > kill_index) {
      EXPECT_EQ(r.server_id, survivor) << "request " << i;
      from_survivor_after += r.server_id == survivor;
    }
    if (r.server_id == survivor && r.attempts > 1) {
      ++failed_over;
      worst_failover_ms = std::max(worst_failover_ms, r.latency_ms);
    } else {
      other_ms += r.latency_ms;
      ++others;
    }
  }
  EXPECT_EQ(timeouts, 0);
  EXPECT_EQ(from_survivor_after, static_cast<int>(n - kill_index - 1));
  EXPECT_GE(client.failovers(), 1u);
  EXPECT_GE(failed_over, 1) << "no request in flight at the kill moved to the survivor";
  EXPECT_EQ(client.foreign_replies(), 0u);
  // The directory shows the victim dead and the survivor alive.
  for (const auto& s : client.servers()) EXPECT_EQ(s.alive, s.server_id == survivor) << s.server_id;
  std::printf(
      "failover: %zu requests, victim %s killed after request %zu, %d re-sent to %s, "
      "%llu failovers, worst failed-over latency %.0f ms (other requests: mean %.0f ms), "
      "replay done %.1f s after the kill\n",
      n, victim.c_str(), kill_index, failed_over, survivor.c_str(), static_cast<unsigned long long>(client.failovers()),
      worst_failover_ms, others ? other_ms / others : 0.0, replay_after_kill_s);
  EXPECT_EQ(servers[survivor]->stop(), 0) << servers[survivor]->log();
}

// Requests addressed to one server are ignored by the other (no double work, no double reply).
TEST(Failover, TargetedRequestsAnsweredOnlyByTheirServer) {
  const World& w = world();
  const int domain = reloc::test::test_domain(1);
  const fs::path dir = reloc::test::make_temp_dir("target");
  auto a = start_server(domain, "srv_a", dir / "srv_a.log");
  auto b = start_server(domain, "srv_b", dir / "srv_b.log");
  reloc::client::ClientOptions o;
  o.dds.domain = domain;
  o.dds.profile = "udp";
  o.robot_id = "robot_t";
  o.timeout_s = 30;
  o.retry_interval_s = 0;
  reloc::client::Client client(o);
  ASSERT_TRUE(client.wait_for_scene("town", 60));
  const auto t0 = std::chrono::steady_clock::now();
  while (client.servers().size() < 2 && std::chrono::steady_clock::now() - t0 < 30s) std::this_thread::sleep_for(50ms);
  const reloc::Sequence seq = reloc::load_dataset(w.data.string()).sequences.at(0);
  std::map<std::string, int> by_server;
  for (const std::string target : {"srv_a", "srv_b", "srv_b"}) {
    reloc::msg::ScanRequest req;
    req.scene("town");
    reloc::dds::fill_scan_points(seq.scan(0), 0.25f, false, req);
    req.target_server(target);
    auto r = client.send(req).get();
    ASSERT_TRUE(r.replied) << r.status;
    EXPECT_EQ(r.server_id, target);
    ++by_server[r.server_id];
  }
  std::this_thread::sleep_for(500ms);  // a second reply would arrive now and count as unmatched
  EXPECT_EQ(client.unmatched_replies(), 0u);
  EXPECT_EQ(by_server["srv_a"], 1);
  EXPECT_EQ(by_server["srv_b"], 2);
}

}  // namespace
