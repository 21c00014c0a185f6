// The client library against an in-process responder on a private domain: replies reach only
// their robot, timeouts resolve, a request with no reply is re-sent to a restarted server,
// request ids are random, not a counter, and `reloc_client replay --rate 0` keeps up to
// --max-in-flight requests outstanding (issue #15).
#include <LocalizationPubSubTypes.h>
#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <gtest/gtest.h>

#include <atomic>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

#include "dds_test_util.hpp"
#include "reloc/client/client.hpp"
#include "reloc/io/cloud_io.hpp"
#include "reloc/io/dataset.hpp"
#include "reloc/io/results_csv.hpp"

using namespace reloc;
namespace fdds = eprosima::fastdds::dds;

namespace {

// Calls fn for every valid request the reader holds, taking them.
template <typename Fn>
void for_each_request(fdds::DataReader* r, Fn&& fn) {
  msg::ScanRequest req;
  fdds::SampleInfo info;
  while (r->take_next_sample(&req, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK)
    if (info.valid_data) fn(req);
}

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

  // Until `readers` reply readers are matched (the clients' reply routes), at most 10 s.
  bool wait_for_reply_readers(int readers) const {
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    fdds::PublicationMatchedStatus st;
    while (writer->get_publication_matched_status(st) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK &&
           st.current_count < readers && std::chrono::steady_clock::now() < end)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    return st.current_count >= readers;
  }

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
    for_each_request(r, [this](const msg::ScanRequest& req) {
      ++received;
      if (!silent) reply(req.robot_id(), req.request_id());
    });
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
  ASSERT_TRUE(server.wait_for_reply_readers(2));  // the reply routes too, not only the requests'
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
  // Both went out together: once robot_a has its stray reply, robot_b would have had anything.
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (a.unmatched_replies() < 1 && std::chrono::steady_clock::now() < end)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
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

namespace {

// A server without compute that takes 40 ms per request, one at a time, declares scene "s" in its
// heartbeat, and records how many requests were outstanding (received, not yet answered) at most.
struct PacedServer : fdds::DataReaderListener {
  std::unique_ptr<reloc::dds::Participant> p;
  fdds::DataWriter *writer = nullptr, *status = nullptr;
  std::mutex mu;
  std::condition_variable cv;
  std::deque<std::pair<std::string, uint64_t>> queue;
  std::size_t outstanding = 0, max_outstanding = 0, answered = 0;
  bool stop = false;
  std::thread worker, heartbeat;

  explicit PacedServer(int domain) {
    reloc::dds::DdsConfig c;
    c.domain = domain;
    p = std::make_unique<reloc::dds::Participant>(c, "paced_server");
    auto* rq = p->topic<msg::ScanRequestPubSubType>(reloc::dds::kScanRequestTopic);
    auto* rp = p->topic<msg::PoseReplyPubSubType>(reloc::dds::kPoseReplyTopic);
    auto* st = p->topic<msg::ServerStatusPubSubType>(reloc::dds::kServerStatusTopic);
    writer = p->writer(rp, reloc::dds::kReplyWriterQos);
    status = p->writer(st, reloc::dds::kStatusWriterQos);
    p->reader(rq, reloc::dds::kRequestReaderQos, this, fdds::StatusMask::data_available());
    worker = std::thread([this] { serve(); });
    heartbeat = std::thread([this] { beat(); });
  }
  ~PacedServer() override {
    {
      std::lock_guard<std::mutex> lock(mu);
      stop = true;
    }
    cv.notify_all();
    worker.join();
    heartbeat.join();
    p->shutdown();
  }
  void beat() {
    msg::ServerStatus s;
    s.server_id("paced");
    msg::SceneEntry e;
    e.scene("s");
    e.version("v1");
    e.voxel_size(0.25f);
    s.scenes().push_back(e);
    s.max_points(100000);
    for (uint64_t seq = 0;; ++seq) {
      s.seq(seq);
      status->write(&s);
      std::unique_lock<std::mutex> lock(mu);
      if (cv.wait_for(lock, std::chrono::milliseconds(100), [this] { return stop; })) return;
    }
  }
  void serve() {
    for (;;) {
      std::pair<std::string, uint64_t> job;
      {
        std::unique_lock<std::mutex> lock(mu);
        cv.wait(lock, [this] { return stop || !queue.empty(); });
        if (stop) return;
        job = queue.front();
        queue.pop_front();
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(40));
      msg::PoseReply rep;
      rep.robot_id(job.first);
      rep.request_id(job.second);
      rep.status(msg::STATUS_OK);
      rep.server_id("paced");
      rep.orientation({0, 0, 0, 1});
      {
        std::lock_guard<std::mutex> lock(mu);
        --outstanding;  // before the write: the client may send the next one as soon as it reads it
        ++answered;
      }
      writer->write(&rep);
    }
  }
  void on_data_available(fdds::DataReader* r) override {
    for_each_request(r, [this](const msg::ScanRequest& req) {
      std::lock_guard<std::mutex> lock(mu);
      queue.emplace_back(req.robot_id(), req.request_id());
      max_outstanding = std::max(max_outstanding, ++outstanding);
      cv.notify_all();
    });
  }
};

// A native dataset of n small scans (one sequence, "seq").
std::filesystem::path write_small_dataset(const std::filesystem::path& root, int n) {
  const auto seq = root / "seq";
  std::filesystem::create_directories(seq / "velodyne");
  std::vector<Pose, Eigen::aligned_allocator<Pose>> poses;
  std::vector<double> times;
  for (int i = 0; i < n; ++i) {
    PointCloud c;
    for (int k = 0; k < 300; ++k) c.push_back({float(k % 17) - 8.f, float(k % 23) - 11.f, float(k % 5) * 0.4f}, 0.5f);
    char name[32];
    std::snprintf(name, sizeof name, "%06d.bin", i);
    write_kitti_bin((seq / "velodyne" / name).string(), c);
    poses.push_back(Pose::Identity());
    times.push_back(0.1 * i);
  }
  write_kitti_poses((seq / "poses.txt").string(), poses);
  write_times((seq / "times.txt").string(), times);
  write_manifest(root.string(), {{"name", "small"}, {"sequences", {{{"name", "seq"}, {"role", "test"}}}}});
  return root;
}

}  // namespace

TEST(ClientLoopback, ReplayAtRateZeroKeepsMaxInFlightRequestsOutstanding) {
  const int domain = test::test_domain();
  const auto dir = test::make_temp_dir("in_flight");
  write_small_dataset(dir / "data", 24);
  for (const int in_flight : {1, 4}) {
    PacedServer server(domain);
    const auto out = dir / ("replay_" + std::to_string(in_flight) + ".csv");
    test::Process replay({test::build_dir() + "/client/reloc_client", "replay", (dir / "data").string(), "--scene", "s",
                          "--rate", "0", "--max-in-flight", std::to_string(in_flight), "--robot-id", "robot_f",
                          "--domain", std::to_string(domain), "--out", out.string(), "--no-progress"},
                         (dir / ("replay_" + std::to_string(in_flight) + ".log")).string());
    ASSERT_TRUE(replay.started());
    ASSERT_EQ(replay.wait(60), 0) << replay.log();
    std::lock_guard<std::mutex> lock(server.mu);
    EXPECT_EQ(server.answered, 24u) << "in flight " << in_flight;
    // Never more than allowed, and the allowance is used: a one-at-a-time replay would stay at 1.
    EXPECT_EQ(server.max_outstanding, static_cast<std::size_t>(in_flight)) << replay.log();
    EXPECT_EQ(read_results_csv(out.string()).size(), 24u);
  }
  std::filesystem::remove_all(dir);
}
