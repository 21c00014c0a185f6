// The client library against an in-process responder on a private domain: replies reach only
// their robot, timeouts resolve, a request with no reply is re-sent to a restarted server, and
// request ids are random, not a counter.
#include <LocalizationPubSubTypes.h>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <gtest/gtest.h>

#include <atomic>
#include <set>
#include <vector>

#include "dds_test_util.hpp"
#include "reloc/client/client.hpp"

using namespace reloc;
namespace fdds = eprosima::fastdds::dds;

namespace {

// Answers every request (or swallows them when `silent`), like a server without compute.
struct Responder : fdds::DataReaderListener {
  std::unique_ptr<reloc::dds::Participant> p;
  fdds::DataWriter* writer = nullptr;
  bool silent = false;
  std::atomic<int> received{0};

  Responder(int domain, bool silent_) : silent(silent_) {
    reloc::dds::DdsConfig c;
    c.domain = domain;
    p = std::make_unique<reloc::dds::Participant>(c, "test_responder");
    auto* rq = p->topic<msg::ScanRequestPubSubType>(reloc::dds::kScanRequestTopic);
    auto* rp = p->topic<msg::PoseReplyPubSubType>(reloc::dds::kPoseReplyTopic);
    writer = p->writer(rp, reloc::dds::kReplyWriterQos);
    p->reader(rq, reloc::dds::kRequestReaderQos, this, fdds::StatusMask::data_available());
  }
  ~Responder() override { p->shutdown(); }

  void reply(const std::string& robot, uint64_t id, msg::ReplyStatus st = msg::STATUS_OK) {
    msg::PoseReply rep;
    rep.robot_id(robot);
    rep.request_id(id);
    rep.status(st);
    rep.server_id("responder");
    rep.orientation({0, 0, 0, 1});
    rep.position({static_cast<double>(id % 1000), 0, 0});
    writer->write(&rep);
  }
  void on_data_available(fdds::DataReader* r) override {
    msg::ScanRequest req;
    fdds::SampleInfo info;
    while (r->take_next_sample(&req, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      ++received;
      if (!silent) reply(req.robot_id(), req.request_id());
    }
  }
};

client::ClientOptions options(int domain, const std::string& robot) {
  client::ClientOptions o;
  o.dds.domain = domain;
  o.robot_id = robot;
  o.timeout_s = 10;
  o.retry_interval_s = 60;  // only the server-match trigger re-sends in these tests
  return o;
}

msg::ScanRequest small_request(int n = 200) {
  msg::ScanRequest r;
  r.scene("s");
  r.layout(msg::LAYOUT_XYZ_F32);
  r.num_points(static_cast<uint32_t>(n));
  r.points().assign(static_cast<std::size_t>(n) * 3, 1.f);
  return r;
}

}  // namespace

TEST(ClientLoopback, EachRobotGetsOnlyItsReplies) {
  const int domain = test::test_domain();
  Responder server(domain, false);
  client::Client a(options(domain, "robot_a")), b(options(domain, "robot_b"));
  ASSERT_TRUE(a.wait_for_server(10));
  ASSERT_TRUE(b.wait_for_server(10));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // reply routes match too
  EXPECT_TRUE(a.content_filtered());
  std::vector<std::future<client::ClientResult>> fa, fb;
  for (int i = 0; i < 20; ++i) {
    fa.push_back(a.send(small_request()));
    fb.push_back(b.send(small_request(100 + i)));
  }
  std::set<uint64_t> ids_a, ids_b;
  for (auto& f : fa) {
    auto r = f.get();
    ASSERT_TRUE(r.replied) << r.status;
    EXPECT_EQ(r.robot_id, "robot_a");
    EXPECT_TRUE(ids_a.insert(r.request_id).second);
  }
  for (auto& f : fb) {
    auto r = f.get();
    ASSERT_TRUE(r.replied) << r.status;
    EXPECT_EQ(r.robot_id, "robot_b");
    EXPECT_TRUE(ids_b.insert(r.request_id).second);
  }
  // Replies for a third robot and an unknown id of robot_a: robot_b must see none of them.
  server.reply("robot_c", 42);
  server.reply("robot_a", 7);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_EQ(a.foreign_replies(), 0u);
  EXPECT_EQ(b.foreign_replies(), 0u);
  EXPECT_EQ(a.unmatched_replies(), 1u);  // the stray id 7 reached robot_a only
  EXPECT_EQ(b.unmatched_replies(), 0u);
  EXPECT_EQ(server.received.load(), 40);
}

TEST(ClientLoopback, TimeoutResolvesTheFuture) {
  const int domain = test::test_domain();
  Responder silent(domain, true);
  auto o = options(domain, "robot_t");
  o.timeout_s = 0.5;
  client::Client c(o);
  ASSERT_TRUE(c.wait_for_server(10));
  auto r = c.send(small_request()).get();
  EXPECT_FALSE(r.replied);
  EXPECT_EQ(r.status, "timeout");
  EXPECT_GE(r.latency_ms, 500.0);
}

TEST(ClientLoopback, RetriesAfterServerRestart) {
  const int domain = test::test_domain();
  auto dead = std::make_unique<Responder>(domain, true);  // takes the request, then "crashes"
  client::Client c(options(domain, "robot_r"));
  ASSERT_TRUE(c.wait_for_server(10));
  auto fut = c.send(small_request());
  const auto t0 = std::chrono::steady_clock::now();
  while (dead->received.load() == 0 && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(5))
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_EQ(dead->received.load(), 1);
  dead.reset();
  Responder fresh(domain, false);
  auto r = fut.get();
  ASSERT_TRUE(r.replied) << r.status;
  EXPECT_EQ(r.attempts, 2);
  EXPECT_EQ(fresh.received.load(), 1);
}

// Request ids are 64 random bits (issue #13): another robot cannot guess the next one to pre-empt
// it, and a restarted client does not repeat the ids its predecessor used.
TEST(ClientLoopback, RequestIdsAreRandom64BitValuesNotACounter) {
  const int domain = test::test_domain();
  Responder server(domain, false);
  std::vector<uint64_t> ids;
  for (int run = 0; run < 2; ++run) {  // the same robot, restarted
    client::Client c(options(domain, "robot_ids"));
    ASSERT_TRUE(c.wait_for_server(10));
    for (int i = 0; i < 16; ++i) {
      const auto r = c.send(small_request()).get();
      ASSERT_TRUE(r.replied) << r.status;
      ids.push_back(r.request_id);
    }
  }
  const std::set<uint64_t> distinct(ids.begin(), ids.end());
  EXPECT_EQ(distinct.size(), ids.size()) << "an id repeated, across requests or across restarts";
  int high = 0, steps_alike = 0;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    EXPECT_NE(ids[i], 0u);
    high += ids[i] >> 48 != 0 ? 1 : 0;  // a clock or a counter leaves the top 16 bits empty
    if (i >= 2) steps_alike += ids[i] - ids[i - 1] == ids[i - 1] - ids[i - 2] ? 1 : 0;
  }
  EXPECT_GE(high, 28);  // P(top 16 bits all zero) = 2^-16 per random id
  EXPECT_EQ(steps_alike, 0) << "ids advance by a constant step";
}
