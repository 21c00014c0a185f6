// Server faults. The server SIGKILLed mid-stream and restarted: the client (not restarted) reports
// the requests that were in flight as timed out, every request resolves exactly once, and requests
// succeed again within 2 s of the new server being ready. A truncated model file announced by
// ModelReady is rejected at load while the previous model keeps answering every request; so is a
// ModelReady that would roll a scene back or whose bundle is not the version it announces.
// (Trainer faults: trainer_fault_test.cpp.)
#include <gtest/gtest.h>

#include <atomic>
#include <deque>
#include <set>

#include "rel_util.hpp"
#include "request_stream.hpp"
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
  o.timeout_s = 2.5;  // above a contended server's latency, below the outage
  o.retry_interval_s = 0;
  o.max_retries = 0;
  client::Client c(o);
  ASSERT_TRUE(c.wait_for_scene("town", 30));
  RequestStream stream(c, synthetic_scan(4000), "town");
  auto pump = [&](double seconds) { stream.pump(seconds); };
  auto& done = stream.done;
  pump(2.0);
  const std::size_t before_kill = done.size() + stream.pending();
  server->signal(SIGKILL);
  EXPECT_EQ(server->wait(10), 128 + SIGKILL);
  const auto killed_at = Clock::now();
  pump(4.0);  // nobody answers: these must time out, not hang
  const auto restart_at = Clock::now();
  server = std::make_unique<Process>(server_args(domain), (dir / "server2.log").string());
  ASSERT_TRUE(server->wait_for_log("ready", 90)) << server->log();
  const auto ready_at = Clock::now();
  pump(5.0);
  stream.finish();  // every future resolves

  std::size_t timeouts_in_gap = 0, replied_before = 0;
  std::optional<double> resume_s;
  for (const auto& [at, r] : done) {
    EXPECT_TRUE(r.replied || r.status == "timeout") << r.status;
    if (r.replied) {
      EXPECT_TRUE(r.code == msg::STATUS_OK || r.code == msg::STATUS_LOW_CONFIDENCE) << r.message;
    }
    if (at < killed_at && r.replied) ++replied_before;
    // Sent while down: only the restarted server can answer (the client re-sends a pending
    // request to a server that appears), so a request whose time-out ran out first timed out.
    const auto answered_at = at + std::chrono::microseconds(static_cast<long>(r.latency_ms * 1e3));
    if (at >= killed_at && at < ready_at) {
      if (r.replied) {
        EXPECT_GT(answered_at, restart_at) << "request " << r.request_id << " answered while no server ran";
      } else {
        ++timeouts_in_gap;
      }
    }
    if (at >= killed_at && at + std::chrono::duration<double>(o.timeout_s) < restart_at) {
      EXPECT_EQ(r.status, "timeout") << "nobody could answer request " << r.request_id;
    }
    // Resumed: the first successful reply after the new server is ready (to any request).
    if (r.replied && answered_at >= ready_at) {
      const double s = std::chrono::duration<double>(answered_at - ready_at).count();
      if (!resume_s || s < *resume_s) resume_s = s;
    }
  }
  EXPECT_GT(done.size(), before_kill);
  std::set<uint64_t> ids;
  for (const auto& d : done) EXPECT_TRUE(ids.insert(d.second.request_id).second) << "resolved twice";
  EXPECT_GT(replied_before, 0u);
  EXPECT_GT(timeouts_in_gap, 0u);
  ASSERT_TRUE(resume_s.has_value()) << "no reply after the restart (" << c.unmatched_replies()
                                    << " replies came after their time-out)\n"
                                    << server->log();
  std::printf("fault: %zu timed out while down, first reply %.2f s after the restarted server was ready\n",
              timeouts_in_gap, *resume_s);
  EXPECT_LT(*resume_s, 2.0);
  EXPECT_EQ(c.foreign_replies(), 0u);
}

TEST(Faults, TruncatedBundleRejectedWhileThePreviousModelServes) {
  const int domain = test_domain();
  const fs::path dir = make_temp_dir("fault_trunc");
  // A bundle of another version, cut in half as by a crash or a full disk mid-copy.
  Process init({bin("tools/model/reloc_model"), "init", "--profile", "tiny", "--out", (dir / "v2").string(), "--scene",
                "town", "--seed", "2"},
               (dir / "init.log").string());
  ASSERT_EQ(init.wait(120), 0) << init.log();
  const fs::path cut = dir / "town_truncated.safetensors";
  fs::copy_file(dir / "v2" / "town.safetensors", cut);
  fs::resize_file(cut, fs::file_size(cut) / 2);

  Process server(server_args(domain, {"--model-root", dir.string()}), (dir / "server.log").string());
  ASSERT_TRUE(server.wait_for_log("ready", 90)) << server.log();
  client::ClientOptions o;
  o.dds.domain = domain;
  o.robot_id = "robot_trunc";
  o.timeout_s = 30;
  client::Client c(o);
  ASSERT_TRUE(c.wait_for_scene("town", 30));
  auto failures = [&] {
    auto s = c.latest_status();
    return s ? s->reload_failures() : 0ull;
  };
  const auto t_start = Clock::now();

  std::atomic<bool> stop{false};
  std::atomic<std::size_t> answered{0};
  std::vector<client::ClientResult> results;
  std::thread load([&] {  // a steady stream with two requests in flight
    const PointCloud scan = synthetic_scan(4000);
    std::deque<std::future<client::ClientResult>> flight;
    while (!stop) {
      flight.push_back(c.localize(scan, "town"));
      if (flight.size() >= 2) {
        results.push_back(flight.front().get());
        flight.pop_front();
        ++answered;
      }
    }
    for (auto& f : flight) results.push_back(f.get());
  });
  while (answered < 3 && Clock::now() - t_start < std::chrono::seconds(30))
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  publish_model_ready(domain, "town", "random-seed-2", cut.string(), bundles().backbone.string());
  const auto t0 = Clock::now();
  while (failures() == 0 && Clock::now() - t0 < std::chrono::seconds(20))
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const std::size_t at_rejection = answered;
  while (answered < at_rejection + 3 && Clock::now() - t0 < std::chrono::seconds(40))
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // and it keeps serving
  stop = true;
  load.join();

  ASSERT_EQ(failures(), 1u) << server.log();
  const auto st = c.latest_status();
  EXPECT_NE(st->last_reload_error().find("town_truncated"), std::string::npos) << st->last_reload_error();
  EXPECT_EQ(st->reloads_total(), 0u);
  ASSERT_EQ(st->scenes().size(), 1u);
  EXPECT_EQ(st->scenes()[0].version(), "random-seed-1");
  ASSERT_GE(results.size(), 6u);
  for (const auto& r : results) {
    ASSERT_TRUE(r.replied) << r.status;
    EXPECT_TRUE(r.code == msg::STATUS_OK || r.code == msg::STATUS_LOW_CONFIDENCE) << r.status << ": " << r.message;
    EXPECT_EQ(r.result.model_version, "random-seed-1");
  }
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(30), 0) << server.log();
}

// ModelReady only moves a scene forward: an event for an older (or the same) version than the one
// served is refused, and so is a bundle whose manifest is not the version the event announced, or
// whose bytes are not the ones the event names by hash.
TEST(Faults, ModelReadyRollbackVersionAndContentMismatchAreRefused) {
  const int domain = test_domain();
  const fs::path dir = make_temp_dir("fault_version");
  Process init({bin("tools/model/reloc_model"), "init", "--profile", "tiny", "--out", (dir / "v2").string(), "--scene",
                "town", "--seed", "2"},
               (dir / "init.log").string());
  ASSERT_EQ(init.wait(120), 0) << init.log();
  fs::create_directories(dir / "v1");
  fs::copy_file(bundles().scene, dir / "v1" / "town.safetensors");

  Process server(server_args(domain, {"--model-root", dir.string()}), (dir / "server.log").string());
  ASSERT_TRUE(server.wait_for_log("ready", 90)) << server.log();
  client::ClientOptions o;
  o.dds.domain = domain;
  o.robot_id = "robot_version";
  o.timeout_s = 30;
  client::Client c(o);
  ASSERT_TRUE(c.wait_for_scene("town", 30));
  auto version = [&] {
    auto s = c.latest_status();
    return s && s->scenes().size() == 1 ? s->scenes()[0].version() : std::string();
  };
  auto failures = [&] {
    auto s = c.latest_status();
    return s ? s->reload_failures() : 0ull;
  };
  auto wait_for = [&](const std::function<bool()>& done) {
    const auto end = Clock::now() + std::chrono::seconds(30);
    while (!done() && Clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    return done();
  };
  const std::string backbone = bundles().backbone.string();

  publish_model_ready(domain, "town", "random-seed-2", (dir / "v2" / "town.safetensors").string(), backbone);
  ASSERT_TRUE(wait_for([&] { return version() == "random-seed-2"; })) << server.log();
  // Rollback: the seed-1 bundle, announced as what it is.
  publish_model_ready(domain, "town", "random-seed-1", (dir / "v1" / "town.safetensors").string(), backbone);
  ASSERT_TRUE(wait_for([&] { return failures() == 1; })) << server.log();
  EXPECT_NE(c.latest_status()->last_reload_error().find("'random-seed-1' is not newer than the served 'random-seed-2'"),
            std::string::npos)
      << c.latest_status()->last_reload_error();
  // The same old bundle announced as a newer version: its manifest says otherwise.
  publish_model_ready(domain, "town", "random-seed-3", (dir / "v1" / "town.safetensors").string(), backbone);
  ASSERT_TRUE(wait_for([&] { return failures() == 2; })) << server.log();
  EXPECT_NE(
      c.latest_status()->last_reload_error().find("bundle is version 'random-seed-1', event announced 'random-seed-3'"),
      std::string::npos)
      << c.latest_status()->last_reload_error();
  // No version announced: nothing to check the manifest against.
  publish_model_ready(domain, "town", "", (dir / "v2" / "town.safetensors").string(), backbone);
  ASSERT_TRUE(wait_for([&] { return failures() == 3; })) << server.log();
  EXPECT_NE(c.latest_status()->last_reload_error().find("the event announced no version"), std::string::npos)
      << c.latest_status()->last_reload_error();
  // The content an event names binds it: other bytes at the path, or no hash at all, load nothing.
  // (A newer bundle, so that only the hash refuses it.)
  Process init3({bin("tools/model/reloc_model"), "init", "--profile", "tiny", "--out", (dir / "v3").string(), "--scene",
                 "town", "--seed", "3"},
                (dir / "init3.log").string());
  ASSERT_EQ(init3.wait(120), 0) << init3.log();
  const std::string v3 = (dir / "v3" / "town.safetensors").string();
  publish_model_ready(domain, "town", "random-seed-3", v3, backbone, sha256_file_hex(bundles().scene.string()));
  ASSERT_TRUE(wait_for([&] { return failures() == 4; })) << server.log();
  EXPECT_NE(c.latest_status()->last_reload_error().find("its bytes hash to " + short_hash(sha256_file_hex(v3))),
            std::string::npos)
      << c.latest_status()->last_reload_error();
  publish_model_ready(domain, "town", "random-seed-3", v3, backbone, std::string());
  ASSERT_TRUE(wait_for([&] { return failures() == 5; })) << server.log();
  EXPECT_NE(c.latest_status()->last_reload_error().find("the event named no content hash"), std::string::npos)
      << c.latest_status()->last_reload_error();
  EXPECT_EQ(version(), "random-seed-2");
  EXPECT_EQ(c.latest_status()->reloads_total(), 1u);
  auto r = c.localize(synthetic_scan(4000), "town").get();
  ASSERT_TRUE(r.replied) << r.status;
  EXPECT_EQ(r.result.model_version, "random-seed-2");
  EXPECT_NE(server.log().find("not newer than the served"), std::string::npos) << "refusals are logged";
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(30), 0) << server.log();
}
