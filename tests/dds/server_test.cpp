// Multi-process tests of reloc_server + reloc_client on private DDS domains, with a tiny random
// bundle (reloc_model init) and a tiny simulated sequence (reloc_sim generate).
#include <LocalizationPubSubTypes.h>
#include <Ros2PubSubTypes.h>
#include <TrainingPubSubTypes.h>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <atomic>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <thread>
#include <map>
#include <set>

#include "dds_test_util.hpp"
#include "reloc/client/client.hpp"
#include "reloc/io/dataset.hpp"
#include "reloc/io/results_csv.hpp"
#include "reloc/io/sha256.hpp"
#include "reloc/models/bundle.hpp"
#include "reloc/models/localizer.hpp"
#include "reloc/dds/convert.hpp"
#include "reloc/dds/motion.hpp"

namespace fs = std::filesystem;
namespace rdds = reloc::dds;
using reloc::test::Process;
using namespace std::chrono_literals;

namespace {

std::string bin(const std::string& rel) {
  return (fs::path(reloc::test::env_or("RELOC_BUILD_DIR", ".")) / rel).string();
}

int run(const std::vector<std::string>& args, const fs::path& log, double timeout_s = 120) {
  Process p(args, log.string());
  int rc = p.wait(timeout_s);
  if (rc != 0) ADD_FAILURE() << args[0] << " failed (" << rc << "):\n" << p.log();
  return rc;
}

// Shared fixtures: built once per test binary run.
struct World {
  fs::path dir, backbone, scene, scene_v2, data;
  std::string sequence;
  std::size_t scans = 0;
};

const World& world() {
  static World shared = [] {
    World w;
    w.dir = reloc::test::make_temp_dir("dds_server");
    run({bin("tools/model/reloc_model"), "init", "--profile", "tiny", "--out", (w.dir / "models").string(), "--scene",
         "town", "--seed", "1"},
        w.dir / "init1.log");
    run({bin("tools/model/reloc_model"), "init", "--profile", "tiny", "--out", (w.dir / "models_v2").string(),
         "--scene", "town", "--seed", "2"},
        w.dir / "init2.log");
    w.backbone = w.dir / "models" / "backbone.safetensors";
    w.scene = w.dir / "models" / "town.safetensors";
    w.scene_v2 = w.dir / "models_v2" / "town.safetensors";
    w.data = w.dir / "data";
    run({bin("tools/sim/reloc_sim"), "generate", "--preset", "tiny", "--out", w.data.string(), "--train", "0", "--test",
         "1", "--scans", "12"},
        w.dir / "sim.log", 300);
    reloc::Dataset ds = reloc::load_dataset(w.data.string());
    w.sequence = ds.sequences.at(0).name;
    w.scans = ds.sequences.at(0).size();
    return w;
  }();
  return shared;
}

std::unique_ptr<Process> start_server(int domain, const fs::path& log, std::vector<std::string> extra) {
  const World& w = world();
  std::vector<std::string> args = {bin("server/reloc_server"),
                                   "--backbone",
                                   w.backbone.string(),
                                   "--domain",
                                   std::to_string(domain),
                                   "--server-id",
                                   "test_server",
                                   "--heartbeat",
                                   "0.2",
                                   "--log-level",
                                   "info"};
  args.insert(args.end(), extra.begin(), extra.end());
  auto p = std::make_unique<Process>(args, log.string());
  EXPECT_TRUE(p->wait_for_log("ready", 60)) << p->log();
  return p;
}

reloc::client::ClientOptions client_options(int domain, const std::string& robot) {
  reloc::client::ClientOptions o;
  o.dds.domain = domain;
  o.robot_id = robot;
  o.timeout_s = 60;
  o.retry_interval_s = 0;
  return o;
}

nlohmann::json summary_of(const std::string& log) {
  const auto at = log.rfind("summary: ");
  if (at == std::string::npos) return {};
  return nlohmann::json::parse(log.substr(at + 9, log.find('\n', at) - at - 9));
}

// Waits (at most 10 s) until the writer matches a reader; false if none did.
bool wait_matched(eprosima::fastdds::dds::DataWriter* w) {
  eprosima::fastdds::dds::PublicationMatchedStatus st;
  const auto t0 = std::chrono::steady_clock::now();
  while (w->get_publication_matched_status(st) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK &&
         st.current_count == 0 && std::chrono::steady_clock::now() - t0 < 10s)
    std::this_thread::sleep_for(20ms);
  return st.current_count > 0;
}

reloc::msg::ScanRequest request_from(const reloc::PointCloud& c, const std::string& scene, float voxel) {
  reloc::msg::ScanRequest r;
  r.scene(scene);
  rdds::fill_scan_points(c, voxel, false, r);
  return r;
}

}  // namespace

TEST(ServerProcess, TwoRobotsReplayExactlyOnceAndBadInputs) {
  const World& w = world();
  ASSERT_GT(w.scans, 0u);
  const int domain = reloc::test::test_domain();
  const fs::path dir = reloc::test::make_temp_dir("two_robots");
  // Batch 1: the in-process comparison below localizes one scan at a time too.
  auto server = start_server(
      domain, dir / "server.log",
      {"--scene-bundle", w.scene.string(), "--max-batch", "1", "--max-points", "300000", "--workers", "2"});
  std::vector<std::unique_ptr<Process>> robots;
  for (std::string r : {"robot_a", "robot_b"})
    robots.push_back(std::make_unique<Process>(
        std::vector<std::string>{bin("client/reloc_client"), "replay", w.data.string(), "--scene", "town", "--sequence",
                                 w.sequence, "--rate", "0", "--robot-id", r, "--domain", std::to_string(domain),
                                 "--out", (dir / (r + ".csv")).string(), "--no-progress"},
        (dir / (r + ".log")).string()));

  // Meanwhile: every bad request of the list gets its status, and the server keeps serving.
  reloc::client::Client bad(client_options(domain, "robot_bad"));
  ASSERT_TRUE(bad.wait_for_scene("town", 30));
  reloc::PointCloud scan = reloc::load_dataset(w.data.string()).sequences[0].scan(0);
  using reloc::msg::ReplyStatus;
  std::vector<std::pair<std::string, std::pair<reloc::msg::ScanRequest, ReplyStatus>>> cases;
  auto good = request_from(scan, "town", 0.25f);
  auto add = [&](const std::string& name, reloc::msg::ScanRequest r, ReplyStatus s) {
    cases.push_back({name, {std::move(r), s}});
  };
  {
    auto r = good;
    r.scene("atlantis");
    add("unknown scene", r, reloc::msg::STATUS_UNKNOWN_SCENE);
  }
  {
    auto r = good;
    r.points().clear();
    r.num_points(0);
    add("empty", r, reloc::msg::STATUS_BAD_INPUT);
  }
  {
    auto r = good;
    r.points().resize(30);
    r.num_points(10);
    add("too few", r, reloc::msg::STATUS_BAD_INPUT);
  }
  {
    auto r = good;
    r.num_points(10'000'000);
    add("too many", r, reloc::msg::STATUS_BAD_INPUT);
  }
  {
    auto r = good;
    r.points()[4] = std::numeric_limits<float>::quiet_NaN();
    add("nan", r, reloc::msg::STATUS_BAD_INPUT);
  }
  {
    auto r = good;
    r.points()[5] = std::numeric_limits<float>::infinity();
    add("inf", r, reloc::msg::STATUS_BAD_INPUT);
  }
  {
    auto r = good;
    r.points()[6] = 5e4f;
    add("absurd", r, reloc::msg::STATUS_BAD_INPUT);
  }
  {
    auto r = good;
    r.layout(static_cast<reloc::msg::PointLayout>(7));
    add("layout", r, reloc::msg::STATUS_BAD_INPUT);
  }
  {
    auto r = good;
    r.points().pop_back();
    add("length", r, reloc::msg::STATUS_BAD_INPUT);
  }
  {
    auto r = good;
    r.voxel_size(0.5f);
    add("voxel size", r, reloc::msg::STATUS_BAD_INPUT);
  }
  {
    auto r = good;
    r.scene("");
    add("empty scene", r, reloc::msg::STATUS_BAD_INPUT);
  }
  {
    auto r = good;
    r.scene(std::string(1000, 's'));
    add("long scene", r, reloc::msg::STATUS_BAD_INPUT);
  }
  for (auto& [name, c] : cases) {
    auto res = bad.send(c.first).get();
    ASSERT_TRUE(res.replied) << name;
    EXPECT_EQ(res.code, c.second) << name << ": " << res.status << " " << res.message;
    EXPECT_FALSE(res.message.empty()) << name;
  }
  auto ok = bad.send(good).get();
  ASSERT_TRUE(ok.replied);
  EXPECT_TRUE(ok.code == reloc::msg::STATUS_OK || ok.code == reloc::msg::STATUS_LOW_CONFIDENCE) << ok.message;
  EXPECT_EQ(ok.result.model_version, "random-seed-1");
  EXPECT_EQ(ok.server_id, "test_server");

  // Duplicate request id: a raw writer sends the same id twice.
  {
    rdds::DdsConfig c;
    c.domain = domain;
    rdds::Participant raw(c, "dup_sender");
    auto* w_t = raw.topic<reloc::msg::ScanRequestPubSubType>(rdds::kScanRequestTopic);
    auto* r_t = raw.topic<reloc::msg::PoseReplyPubSubType>(rdds::kPoseReplyTopic);
    auto* writer = raw.writer(w_t, rdds::kRequestWriterQos);
    auto* reader = raw.reader(raw.filtered_topic(r_t, "dup", "robot_id = %0", {"'robot_dup'"}), rdds::kReplyReaderQos);
    auto dup = good;
    dup.robot_id("robot_dup");
    dup.request_id(77);
    const auto t0 = std::chrono::steady_clock::now();
    eprosima::fastdds::dds::PublicationMatchedStatus pm;
    eprosima::fastdds::dds::SubscriptionMatchedStatus sm;
    while (std::chrono::steady_clock::now() - t0 < 10s) {
      writer->get_publication_matched_status(pm);
      reader->get_subscription_matched_status(sm);
      if (pm.current_count > 0 && sm.current_count > 0) break;
      std::this_thread::sleep_for(20ms);
    }
    // Matched both ways is proven by a reply: probes (empty scans, answered bad_input and not
    // remembered as ids) until one comes back.
    auto take = [&](reloc::msg::PoseReply& rep) {
      eprosima::fastdds::dds::SampleInfo info;
      return reader->take_next_sample(&rep, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK &&
             info.valid_data;
    };
    bool synced = false;
    for (uint64_t probe = 1000; !synced && std::chrono::steady_clock::now() - t0 < 20s; ++probe) {
      reloc::msg::ScanRequest p;
      p.robot_id("robot_dup");
      p.scene("town");
      p.request_id(probe);
      writer->write(&p);
      const auto sent = std::chrono::steady_clock::now();
      reloc::msg::PoseReply rep;
      while (!synced && std::chrono::steady_clock::now() - sent < 250ms)
        if (take(rep))
          synced = true;
        else
          std::this_thread::sleep_for(5ms);
    }
    ASSERT_TRUE(synced) << "no reply to a probe";
    writer->write(&dup);
    writer->write(&dup);
    // The deadline counts from the writes: the replays keep the server's two workers busy, and
    // on a loaded 2-core machine the sync above can take most of its own 20 s.
    const auto written = std::chrono::steady_clock::now();
    std::vector<ReplyStatus> got;
    while (got.size() < 2 && std::chrono::steady_clock::now() - written < 60s) {
      reloc::msg::PoseReply rep;
      if (!take(rep)) {
        std::this_thread::sleep_for(20ms);
        continue;
      }
      if (rep.request_id() >= 1000) continue;  // a late probe's reply
      EXPECT_EQ(rep.request_id(), 77u);
      got.push_back(rep.status());
    }
    std::string statuses;
    for (auto st : got) statuses += std::to_string(static_cast<int>(st)) + " ";
    ASSERT_EQ(got.size(), 2u) << "statuses: " << statuses << "\nserver log:\n" << server->log();
    EXPECT_EQ(std::count(got.begin(), got.end(), reloc::msg::STATUS_DUPLICATE), 1) << statuses;
  }

  // Both replays: every scan answered exactly once, each robot saw only its own replies.
  for (std::size_t i = 0; i < robots.size(); ++i) {
    ASSERT_EQ(robots[i]->wait(180), 0) << robots[i]->log();
    nlohmann::json s = summary_of(robots[i]->log());
    ASSERT_FALSE(s.is_null()) << robots[i]->log();
    EXPECT_EQ(s["requests"].get<std::size_t>(), w.scans);
    EXPECT_EQ(s["foreign_replies"].get<int>(), 0);
    EXPECT_EQ(s["unmatched_replies"].get<int>(), 0);
    EXPECT_FALSE(s["statuses"].contains("timeout")) << s.dump();
  }
  auto rows_a = reloc::read_results_csv((dir / "robot_a.csv").string());
  auto rows_b = reloc::read_results_csv((dir / "robot_b.csv").string());
  ASSERT_EQ(rows_a.size(), w.scans);
  ASSERT_EQ(rows_b.size(), w.scans);

  // The server's poses are what the Localizer gives in-process on the same (voxelized) input.
  auto loc = reloc::Localizer::open(w.backbone.string());
  loc->load_scene(w.scene.string());
  // By value: a reference into the temporary Dataset would dangle (garbage scan paths).
  const reloc::Sequence seq = reloc::load_dataset(w.data.string()).sequences.at(0);
  int compared = 0;
  for (std::size_t i = 0; i < w.scans; ++i) {
    EXPECT_EQ(rows_a[i].index, static_cast<int>(i));
    auto req = request_from(seq.scan(i), "town", 0.25f);
    reloc::PointCloud sent = rdds::scan_request_to_cloud(req);
    auto res = loc->localize({reloc::LocalizeQuery{"town", &sent}}).at(0);
    for (const auto* rows : {&rows_a, &rows_b}) {
      const auto& row = (*rows)[i];
      ASSERT_EQ(row.has_pose(), res.ok && res.solve.valid) << row.status << " " << res.error;
      if (!row.has_pose()) continue;
      EXPECT_LT((row.t - res.solve.T_world_lidar.translation()).norm(), 1e-3) << "scan " << i;
      EXPECT_EQ(row.inliers, res.solve.num_inliers) << "scan " << i;
      ++compared;
    }
  }
  EXPECT_GT(compared, 0);
  auto st = bad.latest_status();
  ASSERT_TRUE(st.has_value());
  EXPECT_EQ(st->scenes().size(), 1u);
  EXPECT_GE(st->errors_total(), cases.size() + 1);
  server->signal(SIGTERM);
  EXPECT_EQ(server->wait(30), 0) << server->log();
}

TEST(ServerProcess, OverloadGetsImmediateRepliesNeverSilence) {
  const World& w = world();
  const int domain = reloc::test::test_domain();
  const fs::path dir = reloc::test::make_temp_dir("overload");
  auto server =
      start_server(domain, dir / "server.log",
                   {"--scene-bundle", w.scene.string(), "--queue", "1", "--workers", "1", "--max-batch", "1"});
  reloc::client::Client c(client_options(domain, "robot_o"));
  ASSERT_TRUE(c.wait_for_scene("town", 30));
  auto req = request_from(reloc::load_dataset(w.data.string()).sequences[0].scan(0), "town", 0.25f);
  std::vector<std::future<reloc::client::ClientResult>> futs;
  for (int i = 0; i < 12; ++i) futs.push_back(c.send(req));
  std::map<std::string, int> counts;
  for (auto& f : futs) {
    auto r = f.get();
    ASSERT_TRUE(r.replied) << r.status;
    ++counts[r.status];
  }
  EXPECT_GT(counts["overloaded"], 0);
  EXPECT_GT(counts["ok"] + counts["low_confidence"], 0);
  EXPECT_EQ(counts["overloaded"] + counts["ok"] + counts["low_confidence"], 12);
}

namespace {
// A writer of the server's request type whose samples are not CDR: the encapsulation bytes wrong
// (the generated deserializer throws BadParamException) or a string length past the sample (it
// throws NotEnoughMemoryException). What a broken or hostile participant can put on the wire.
class MalformedScanRequestType : public reloc::msg::ScanRequestPubSubType {
 public:
  explicit MalformedScanRequestType(std::vector<uint8_t> bytes = {}) : bytes_(std::move(bytes)) {}
  bool serialize(void*, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override {
    const std::vector<uint8_t>& b = bytes_.empty() ? next() : bytes_;
    std::memcpy(payload->data, b.data(), b.size());
    payload->length = static_cast<uint32_t>(b.size());
    return true;
  }

 private:
  static const std::vector<uint8_t>& next() {
    static const std::vector<std::vector<uint8_t>> kinds = {
        {0x7f, 0x01, 0x00, 0x00, 0xff, 0xff, 0xff, 0xff},  // no CDR encapsulation
        {0x00, 0x01, 0x00, 0x00, 0xf0, 0xff, 0xff, 0x7f, 'r', '1'}};  // a 2 GB robot id in 10 bytes
    static std::size_t i = 0;
    return kinds[i++ % kinds.size()];
  }
  std::vector<uint8_t> bytes_;
};
}  // namespace

// Samples the generated deserializer throws on are dropped: the server keeps running and answers
// the next real request (before the checked type, the first such sample ended the process).
TEST(ServerProcess, MalformedSamplesAreDroppedAndTheServerKeepsServing) {
  const World& w = world();
  const int domain = reloc::test::test_domain();
  const fs::path dir = reloc::test::make_temp_dir("malformed");
  auto server = start_server(domain, dir / "server.log", {"--scene-bundle", w.scene.string()});
  reloc::client::Client c(client_options(domain, "robot_m"));
  ASSERT_TRUE(c.wait_for_scene("town", 30));
  {
    rdds::DdsConfig cfg;
    cfg.domain = domain;
    rdds::Participant p(cfg, "test_malformed");
    auto* t = p.topic<MalformedScanRequestType>(rdds::kScanRequestTopic);
    auto* wr = p.writer(t, rdds::kRequestWriterQos);
    ASSERT_TRUE(wait_matched(wr)) << "the server's request reader never matched";
    for (int i = 0; i < 4; ++i) {
      reloc::msg::ScanRequest key;
      key.robot_id("robot_bad" + std::to_string(i));
      ASSERT_TRUE(wr->write(&key));  // 2.9: write(void*) returns bool
    }
    ASSERT_EQ(wr->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0)),
              eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK);
  }
  auto req = request_from(reloc::load_dataset(w.data.string()).sequences[0].scan(0), "town", 0.25f);
  auto r = c.send(req).get();
  ASSERT_TRUE(r.replied) << "no reply after the malformed samples:\n" << server->log();
  EXPECT_TRUE(r.status == "ok" || r.status == "low_confidence") << r.status;
  EXPECT_EQ(server->stop(), 0) << server->log();
}

namespace {
// The event names the bundle's content hash: `sha256`, else the hash of `path` as this process
// sees it (a path relative to the server's model root needs it given).
void publish_model_ready(int domain, const std::string& scene, const std::string& version, const std::string& path,
                         const std::string& backbone, std::string sha256 = "") {
  rdds::DdsConfig c;
  c.domain = domain;
  rdds::Participant p(c, "test_trainer");
  auto* t = p.topic<reloc::msg::ModelReadyPubSubType>(rdds::kModelReadyTopic);
  auto* w = p.writer(t, rdds::kEventWriterQos);
  wait_matched(w);
  reloc::msg::ModelReady ev;
  ev.scene(scene);
  ev.version(version);
  ev.path(path);
  ev.backbone_path(backbone);
  if (sha256.empty() && fs::exists(path)) sha256 = reloc::sha256_file_hex(path);
  ev.sha256(sha256);
  w->write(&ev);
  // Reliable delivery needs the writer alive until acknowledged.
  w->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0));
}

std::string scene_version(reloc::client::Client& c) {
  auto st = c.latest_status();
  if (!st) return "";
  for (const auto& e : st->scenes())
    if (e.scene() == "town") return e.version();
  return "";
}
}  // namespace

TEST(ServerProcess, ModelSwapUnderLoadFailsNoRequest) {
  const World& w = world();
  const int domain = reloc::test::test_domain();
  const fs::path dir = reloc::test::make_temp_dir("swap");
  auto server =
      start_server(domain, dir / "server.log",
                   {"--scenes", w.backbone.parent_path().string(), "--workers", "2", "--model-root", w.dir.string()});
  reloc::client::Client c(client_options(domain, "robot_s"));
  ASSERT_TRUE(c.wait_for_scene("town", 30));
  // By value: a reference into the temporary Dataset would dangle (garbage scan paths).
  const reloc::Sequence seq = reloc::load_dataset(w.data.string()).sequences.at(0);
  std::atomic<bool> stop{false};
  std::atomic<int> answered_v1{0}, answered_v2{0};
  std::vector<reloc::client::ClientResult> results;
  std::thread load([&] {
    std::size_t i = 0;
    std::deque<std::future<reloc::client::ClientResult>> flight;
    auto collect = [&](reloc::client::ClientResult r) {
      if (r.result.model_version == "random-seed-1") ++answered_v1;
      if (r.result.model_version == "random-seed-2") ++answered_v2;
      results.push_back(std::move(r));
    };
    while (!stop) {
      flight.push_back(c.localize(seq.scan(i++ % seq.size()), "town"));
      if (flight.size() >= 3) {
        collect(flight.front().get());
        flight.pop_front();
      }
    }
    for (auto& f : flight) collect(f.get());
  });
  // Conditions, not sleeps: a few answers by the old model, the swap, a few by the new one.
  auto wait_until = [](const std::function<bool()>& done, std::chrono::seconds limit) {
    const auto t = std::chrono::steady_clock::now();
    while (!done() && std::chrono::steady_clock::now() - t < limit) std::this_thread::sleep_for(20ms);
  };
  wait_until([&] { return answered_v1 >= 3; }, 60s);
  publish_model_ready(domain, "town", "random-seed-2", w.scene_v2.string(), w.backbone.string());
  wait_until([&] { return scene_version(c) == "random-seed-2"; }, 30s);
  wait_until([&] { return answered_v2 >= 3; }, 60s);
  stop = true;
  load.join();
  EXPECT_EQ(scene_version(c), "random-seed-2") << server->log();
  std::set<std::string> versions;
  for (const auto& r : results) {
    ASSERT_TRUE(r.replied) << r.status;
    EXPECT_TRUE(r.code == reloc::msg::STATUS_OK || r.code == reloc::msg::STATUS_LOW_CONFIDENCE)
        << r.status << ": " << r.message;
    versions.insert(r.result.model_version);
  }
  EXPECT_TRUE(versions.count("random-seed-1")) << results.size() << " results";
  EXPECT_TRUE(versions.count("random-seed-2")) << results.size() << " results";
}

TEST(ServerProcess, CorruptBundleKeepsTheOldModelServing) {
  const World& w = world();
  const int domain = reloc::test::test_domain();
  const fs::path dir = reloc::test::make_temp_dir("corrupt");
  const fs::path scenes = dir / "scenes";
  fs::create_directories(scenes);
  fs::copy_file(w.scene, scenes / "town.safetensors");
  auto server = start_server(domain, dir / "server.log",
                             {"--scenes", scenes.string(), "--workers", "1", "--model-root", dir.string()});
  reloc::client::Client c(client_options(domain, "robot_c"));
  ASSERT_TRUE(c.wait_for_scene("town", 30));
  // A copy of the v2 bundle with flipped data bytes: its checksum no longer matches.
  const fs::path bad = dir / "town_bad.safetensors";
  fs::copy_file(w.scene_v2, bad);
  {
    std::fstream f(bad, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(fs::file_size(bad) - 64));
    const char junk[16] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};
    f.write(junk, sizeof(junk));
  }
  publish_model_ready(domain, "town", "random-seed-2", bad.string(), w.backbone.string());
  const auto t0 = std::chrono::steady_clock::now();
  auto failures = [&] {
    auto s = c.latest_status();
    return s ? s->reload_failures() : 0ull;
  };
  while (failures() == 0 && std::chrono::steady_clock::now() - t0 < 20s) std::this_thread::sleep_for(50ms);
  ASSERT_EQ(failures(), 1u) << server->log();
  EXPECT_NE(c.latest_status()->last_reload_error().find("town_bad"), std::string::npos);
  EXPECT_EQ(scene_version(c), "random-seed-1");
  // SIGHUP with a truncated bundle in the scenes dir: rejected too, old model still serving.
  fs::copy_file(w.scene_v2, scenes / "town_v2.safetensors");
  fs::resize_file(scenes / "town_v2.safetensors", fs::file_size(w.scene_v2) / 2);
  server->signal(SIGHUP);
  EXPECT_TRUE(server->wait_for_log("rescan:", 20)) << server->log();
  const auto t1 = std::chrono::steady_clock::now();
  while (failures() < 2 && std::chrono::steady_clock::now() - t1 < 20s) std::this_thread::sleep_for(50ms);
  ASSERT_EQ(failures(), 2u) << "the truncated bundle's rejection is counted\n" << server->log();
  EXPECT_NE(c.latest_status()->last_reload_error().find("town_v2"), std::string::npos)
      << c.latest_status()->last_reload_error();
  EXPECT_EQ(scene_version(c), "random-seed-1");
  auto req = request_from(reloc::load_dataset(w.data.string()).sequences[0].scan(1), "town", 0.25f);
  auto r = c.send(req).get();
  ASSERT_TRUE(r.replied);
  EXPECT_TRUE(r.code == reloc::msg::STATUS_OK || r.code == reloc::msg::STATUS_LOW_CONFIDENCE) << r.message;
  EXPECT_EQ(r.result.model_version, "random-seed-1");
  server->signal(SIGTERM);
  EXPECT_EQ(server->wait(30), 0) << server->log();
}

TEST(ServerProcess, TheBundleGateDecidesOkUnlessTheOperatorGaveThresholds) {
  const World& w = world();
  const int domain = reloc::test::test_domain();
  const fs::path dir = reloc::test::make_temp_dir("gate");
  // A gate no pose passes (1e6 inliers), stored by reloc_model set-gate.
  const fs::path gate_json = dir / "gate.json";
  std::ofstream(gate_json) << nlohmann::json{{"reachable", true},
                                             {"gate", {{"min_inliers", 1000000}, {"min_inlier_ratio", 0.5}}},
                                             {"target_precision", 0.99},
                                             {"precision", 1.0},
                                             {"coverage", 0.5},
                                             {"date", "2026-12-21T10:00:00Z"}}
                                  .dump();
  const fs::path gated = dir / "town.safetensors";
  ASSERT_EQ(run({bin("tools/model/reloc_model"), "set-gate", "--bundle", w.scene.string(), "--gate", gate_json.string(),
                 "--out", gated.string()},
                dir / "set_gate.log"),
            0);
  const auto scan = reloc::load_dataset(w.data.string()).sequences[0].scan(0);
  // The reply under `extra` server options; the server's log.
  auto reply_with = [&](const std::string& name, std::vector<std::string> extra) {
    std::vector<std::string> args = {"--scene-bundle", gated.string(), "--workers", "1"};
    args.insert(args.end(), extra.begin(), extra.end());
    auto server = start_server(domain, dir / (name + ".log"), args);
    reloc::client::Client c(client_options(domain, "robot_" + name));
    EXPECT_TRUE(c.wait_for_scene("town", 30));
    auto r = c.send(request_from(scan, "town", 0.25f)).get();
    EXPECT_TRUE(r.replied) << name;
    server->signal(SIGTERM);
    EXPECT_EQ(server->wait(30), 0) << server->log();
    return std::make_pair(r, server->log());
  };
  const std::string no_pose = "no pose: ";
  {  // the bundle's gate
    const auto [r, log] = reply_with("bundle", {});
    EXPECT_NE(log.find("scene 'town' confidence gate: min_inliers 1000000, min_inlier_ratio 0.5: the bundle's gate "
                       "(calibrated 2026-12-21T10:00:00Z"),
              std::string::npos)
        << log;
    EXPECT_EQ(r.code, reloc::msg::STATUS_LOW_CONFIDENCE) << r.message;
    if (r.message.rfind(no_pose, 0) != 0) {  // a pose, refused by the gate, which the message names
      EXPECT_NE(r.message.find("(thresholds 1000000, 0.500000)"), std::string::npos) << r.message;
    }
  }
  {  // both given: the command line's, the bundle's gate is not used
    const auto [r, log] = reply_with("cli", {"--min-inliers", "0", "--min-inlier-ratio", "0"});
    EXPECT_NE(log.find("scene 'town' confidence gate: min_inliers 0, min_inlier_ratio 0: the command line's"),
              std::string::npos)
        << log;
    if (r.message.rfind(no_pose, 0) != 0) {
      EXPECT_EQ(r.code, reloc::msg::STATUS_OK) << r.message;
    }
  }
  {  // one given: it wins for its own threshold
    const auto [r, log] = reply_with("mixed", {"--min-inliers", "3"});
    EXPECT_NE(log.find("min_inliers 3, min_inlier_ratio 0.5: --min-inliers with the bundle's min_inlier_ratio"),
              std::string::npos)
        << log;
    if (r.code == reloc::msg::STATUS_LOW_CONFIDENCE && r.message.rfind(no_pose, 0) != 0) {
      EXPECT_NE(r.message.find("(thresholds 3, 0.500000)"), std::string::npos) << r.message;
    }
  }
}

TEST(ServerProcess, ModelReadyOutsideTheModelRootIsRejected) {
  const World& w = world();
  const int domain = reloc::test::test_domain();
  const fs::path dir = reloc::test::make_temp_dir("confine");
  const fs::path root = dir / "root", outside = dir / "outside";
  fs::create_directories(root / "scenes");
  fs::create_directories(outside);
  fs::copy_file(w.scene, root / "scenes" / "town.safetensors");
  fs::copy_file(w.scene_v2, outside / "town.safetensors");  // a valid bundle, in the wrong place
  fs::create_symlink(outside / "town.safetensors", root / "link.safetensors");
  auto server = start_server(domain, dir / "server.log",
                             {"--scenes", (root / "scenes").string(), "--workers", "1", "--model-root", root.string()});
  reloc::client::Client c(client_options(domain, "robot_m"));
  ASSERT_TRUE(c.wait_for_scene("town", 30));
  auto failures = [&] {
    auto s = c.latest_status();
    return s ? s->reload_failures() : 0ull;
  };
  const std::vector<std::string> escapes = {(root / ".." / "outside" / "town.safetensors").string(),
                                            (outside / "town.safetensors").string(),
                                            (root / "link.safetensors").string(), "../outside/town.safetensors"};
  for (std::size_t i = 0; i < escapes.size(); ++i) {
    publish_model_ready(domain, "town", "random-seed-2", escapes[i], w.backbone.string());
    const auto t0 = std::chrono::steady_clock::now();
    while (failures() < i + 1 && std::chrono::steady_clock::now() - t0 < 20s) std::this_thread::sleep_for(50ms);
    ASSERT_EQ(failures(), i + 1) << escapes[i] << "\n" << server->log();
    EXPECT_NE(c.latest_status()->last_reload_error().find("outside the model root"), std::string::npos)
        << c.latest_status()->last_reload_error();
    EXPECT_EQ(scene_version(c), "random-seed-1") << escapes[i];
  }
  EXPECT_NE(server->log().find("outside the model root"), std::string::npos);  // logged with the reason
  // The same bundle inside the root (also via a relative path) loads.
  fs::copy_file(w.scene_v2, root / "town_v2.safetensors");
  publish_model_ready(domain, "town", "random-seed-2", "town_v2.safetensors", w.backbone.string(),
                      reloc::sha256_file_hex((root / "town_v2.safetensors").string()));
  const auto t0 = std::chrono::steady_clock::now();
  while (scene_version(c) != "random-seed-2" && std::chrono::steady_clock::now() - t0 < 30s)
    std::this_thread::sleep_for(50ms);
  EXPECT_EQ(scene_version(c), "random-seed-2") << server->log();
  EXPECT_EQ(failures(), escapes.size());
  server->signal(SIGTERM);
  EXPECT_EQ(server->wait(30), 0) << server->log();
}

namespace {
// A copy of a bundle with its manifest's backbone hash set ("" removes it); the checksum covers the
// data, not the manifest.
void stamp_backbone(const fs::path& src, const fs::path& dst, const std::string& sha) {
  reloc::models::SafetensorsFile f = reloc::models::read_safetensors(src.string());
  nlohmann::json j = nlohmann::json::parse(f.metadata.at("manifest"));
  if (sha.empty())
    j.erase("backbone_sha256");
  else
    j["backbone_sha256"] = sha;
  f.metadata["manifest"] = j.dump();
  reloc::models::write_safetensors(dst.string(), f);
}
}  // namespace

// A server started on a model root that holds only a backbone: no --backbone (found in the root),
// no scenes; it says 0 scenes, answers unknown_scene, and a ModelReady loads the first scene.
// Backbones are compared by content: a scene trained against the same bytes at another path loads,
// one trained against other bytes is refused naming both hashes, an old manifest without a hash
// is compared by the announced path (and the log says so).
TEST(ServerProcess, StartsWithNoSceneAndChecksBackbonesByContent) {
  const World& w = world();
  const int domain = reloc::test::test_domain();
  const fs::path dir = reloc::test::make_temp_dir("no_scene");
  const fs::path root = dir / "root";
  fs::create_directories(root);
  fs::copy_file(w.backbone, root / "backbone.safetensors");
  const std::string sha = reloc::sha256_file_hex(w.backbone.string());
  const std::string sha_v2 = reloc::sha256_file_hex((w.dir / "models_v2" / "backbone.safetensors").string());
  ASSERT_NE(sha, sha_v2);
  stamp_backbone(w.scene, root / "town_same.safetensors", sha);
  stamp_backbone(w.scene_v2, root / "town_other.safetensors", sha_v2);
  stamp_backbone(w.scene_v2, root / "town_old.safetensors", "");

  Process server({bin("server/reloc_server"), "--model-root", root.string(), "--domain", std::to_string(domain),
                  "--server-id", "empty_server", "--heartbeat", "0.2", "--workers", "1"},
                 (dir / "server.log").string());
  ASSERT_TRUE(server.wait_for_log("ready", 60)) << server.log();
  EXPECT_NE(server.log().find("serving 0 scenes"), std::string::npos) << server.log();
  EXPECT_NE(server.log().find((root / "backbone.safetensors").string()), std::string::npos) << server.log();
  reloc::client::Client c(client_options(domain, "robot_e"));
  const auto t0 = std::chrono::steady_clock::now();
  while (!c.latest_status() && std::chrono::steady_clock::now() - t0 < 30s) std::this_thread::sleep_for(50ms);
  ASSERT_TRUE(c.latest_status()) << server.log();
  EXPECT_EQ(c.latest_status()->scenes().size(), 0u);
  const reloc::PointCloud scan = reloc::load_dataset(w.data.string()).sequences[0].scan(0);
  auto r = c.send(request_from(scan, "town", 0.25f)).get();
  ASSERT_TRUE(r.replied) << r.status;
  EXPECT_EQ(r.code, reloc::msg::STATUS_UNKNOWN_SCENE) << r.message;

  auto failures = [&] {
    auto s = c.latest_status();
    return s ? s->reload_failures() : 0ull;
  };
  auto wait_failures = [&](uint64_t n) {
    const auto t1 = std::chrono::steady_clock::now();
    while (failures() < n && std::chrono::steady_clock::now() - t1 < 20s) std::this_thread::sleep_for(50ms);
    return failures();
  };
  // Other bytes: refused, both hashes named; still 0 scenes.
  const auto sha_of = [&](const char* name) { return reloc::sha256_file_hex((root / name).string()); };
  publish_model_ready(domain, "town", "random-seed-2", "town_other.safetensors", w.backbone.string(),
                      sha_of("town_other.safetensors"));
  ASSERT_EQ(wait_failures(1), 1u) << server.log();
  const std::string err = c.latest_status()->last_reload_error();
  EXPECT_NE(err.find(sha_v2.substr(0, 12)), std::string::npos) << err;
  EXPECT_NE(err.find(sha.substr(0, 12)), std::string::npos) << err;
  EXPECT_EQ(scene_version(c), "");
  // No hash, announced with a backbone at another path: the old path rule refuses it.
  publish_model_ready(domain, "town", "random-seed-2", "town_old.safetensors",
                      (w.dir / "models_v2" / "backbone.safetensors").string(), sha_of("town_old.safetensors"));
  ASSERT_EQ(wait_failures(2), 2u) << server.log();
  EXPECT_NE(c.latest_status()->last_reload_error().find("needs backbone"), std::string::npos)
      << c.latest_status()->last_reload_error();
  EXPECT_NE(server.log().find("no backbone hash in its manifest"), std::string::npos) << server.log();
  // Same bytes, announced at the trainer's path (not the server's): loads and serves.
  publish_model_ready(domain, "town", "random-seed-1", "town_same.safetensors", w.backbone.string(),
                      sha_of("town_same.safetensors"));
  const auto t2 = std::chrono::steady_clock::now();
  while (scene_version(c) != "random-seed-1" && std::chrono::steady_clock::now() - t2 < 30s)
    std::this_thread::sleep_for(50ms);
  ASSERT_EQ(scene_version(c), "random-seed-1") << server.log();
  r = c.localize(scan, "town").get();
  ASSERT_TRUE(r.replied) << r.status;
  EXPECT_TRUE(r.code == reloc::msg::STATUS_OK || r.code == reloc::msg::STATUS_LOW_CONFIDENCE) << r.message;
  EXPECT_EQ(r.result.model_version, "random-seed-1");
  EXPECT_EQ(failures(), 2u);
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(30), 0) << server.log();
}

// No --backbone and none in the model root: a clear message, exit 2, before any DDS.
TEST(ServerProcess, NoBackboneAnywhereExitsWithAClearMessage) {
  const fs::path dir = reloc::test::make_temp_dir("no_backbone");
  Process server({bin("server/reloc_server"), "--model-root", dir.string(), "--domain", "0"},
                 (dir / "server.log").string());
  EXPECT_EQ(server.wait(30), 2) << server.log();
  EXPECT_NE(server.log().find("no backbone: give --backbone FILE or put backbone.safetensors into --model-root"),
            std::string::npos)
      << server.log();
}

// Issue #16 over DDS: a robot that sends motion hints gets a TrackReply with each localized scan;
// one that sends none is served exactly as before; a hint the server cannot use is refused.
// The tiny random model gives no useful scan pose, so the track coasts on the odometry from the
// initial pose: its fused pose must follow the ground truth as the odometry does.
TEST(ServerProcess, TrackedRobotsGetTheirTrackAndOthersAreServedAsBefore) {
  const World& w = world();
  const reloc::Dataset ds = reloc::load_dataset(w.data.string());
  const reloc::Sequence& seq = ds.sequences.at(0);
  ASSERT_EQ(seq.odometry.size(), seq.size()) << "reloc_sim wrote no odometry.txt";
  const int domain = reloc::test::test_domain();
  const fs::path dir = reloc::test::make_temp_dir("tracked");
  // Random-model scans that happened to agree with each other would re-localize the track (and
  // ten rejected ones drop it): this test is about the coasting, so neither may happen here.
  auto server = start_server(
      domain, dir / "server.log",
      {"--scene-bundle", w.scene.string(), "--track-relocalize-after", "1000", "--track-lost-after", "1000"});

  reloc::client::Client tracked(client_options(domain, "robot_tracked"));
  reloc::client::Client alone(client_options(domain, "robot_alone"));
  ASSERT_TRUE(tracked.wait_for_scene("town", 30));
  ASSERT_TRUE(alone.wait_for_scene("town", 30));
  ASSERT_TRUE(tracked.wait_for_server(30));
  ASSERT_TRUE(alone.wait_for_server(30));

  const std::size_t n = std::min<std::size_t>(8, seq.size());
  for (std::size_t i = 0; i < n; ++i) {
    const reloc::PointCloud cloud = seq.scan(i);
    reloc::client::ScanOptions so;
    so.track = true;
    if (i == 0) {
      reloc::ScanPose initial;
      initial.T_world_lidar = seq.T_world_lidar[0];
      initial.covariance = reloc::Matrix6d::Identity() * 1e-4;
      so.initial_pose = initial;
    } else {
      so.motion = seq.odometry[i];
    }
    const auto r = tracked.localize(cloud, "town", so).get();
    ASSERT_TRUE(r.replied) << r.status << " " << r.message;
    ASSERT_TRUE(r.track) << "scan " << i << ": no TrackReply (" << r.status << ")";
    EXPECT_EQ(r.track->request_id(), r.request_id);
    EXPECT_EQ(r.track->server_id(), "test_server");
    EXPECT_EQ(r.track->state(), reloc::msg::TRACK_TRACKING) << "scan " << i;
    EXPECT_EQ(r.track->motion_used(), i > 0) << "scan " << i;
    const reloc::ScanPose fused = rdds::track_reply_pose(*r.track);
    // 1 % odometry drift over a few metres, unless a (random-model) scan pose was fused.
    if (!r.track->scan_used()) {
      EXPECT_LT((fused.T_world_lidar.translation() - seq.T_world_lidar[i].translation()).norm(), 1.0) << "scan " << i;
    }
    EXPECT_GT(fused.covariance(3, 3), 0.0);
    EXPECT_GE(r.track->track_ms(), 0.0f);

    const auto plain = alone.localize(cloud, "town").get();
    ASSERT_TRUE(plain.replied);
    EXPECT_FALSE(plain.track);
  }

  // A motion hint with a covariance that is not positive definite: refused, as a bad scan is.
  reloc::client::ScanOptions bad;
  bad.motion = reloc::OdometryStep{Eigen::Isometry3d::Identity(), -reloc::Matrix6d::Identity()};
  const auto r = tracked.localize(seq.scan(0), "town", bad).get();
  EXPECT_EQ(r.code, reloc::msg::STATUS_BAD_INPUT) << r.status;
  EXPECT_NE(r.message.find("motion hint refused"), std::string::npos) << r.message;
  ASSERT_TRUE(r.track);
  EXPECT_EQ(r.track->state(), reloc::msg::TRACK_BAD_HINT);

  // The replay client with the dataset's odometry: a track row per scan, --out holding them.
  const fs::path out = dir / "replay.csv", track_csv = dir / "track.csv";
  Process replay({bin("client/reloc_client"), "replay", w.data.string(), "--scene", "town", "--sequence", w.sequence,
                  "--rate", "0", "--robot-id", "robot_replay", "--domain", std::to_string(domain), "--odometry",
                  "--out", out.string(), "--track-out", track_csv.string(), "--no-progress"},
                 (dir / "replay.log").string());
  ASSERT_EQ(replay.wait(120), 0) << replay.log();
  std::ifstream in(track_csv);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line.rfind("index,timestamp,status,state,", 0), 0u) << line;
  std::size_t rows = 0;
  const std::set<std::string> states = {"none", "global", "tracking", "lost"};
  while (std::getline(in, line)) {
    ++rows;
    const auto a = line.find(',', line.find(',', line.find(',') + 1) + 1);
    const std::string state = line.substr(a + 1, line.find(',', a + 1) - a - 1);
    EXPECT_TRUE(states.count(state)) << line;
  }
  EXPECT_EQ(rows, w.scans);
  EXPECT_EQ(reloc::read_results_csv(out.string()).size(), w.scans);
}

// A ROS 2 robot on the PointCloud2 front with --ros2-odometry: its nav_msgs/Odometry goes with
// each cloud as the motion since the one before, the server tracks it, and the fused pose comes
// back on /NS/reloc/tracked_pose with the cloud's stamp; the cloud's diagnostic says what the track
// did with it.
sensor_msgs::msg::dds_::PointCloud2_ to_pointcloud2(const reloc::PointCloud& cloud, int32_t sec) {
  sensor_msgs::msg::dds_::PointCloud2_ m;
  m.header().stamp().sec(sec);
  m.header().frame_id("lidar");
  m.height(1);
  m.width(static_cast<uint32_t>(cloud.size()));
  const char* names[] = {"x", "y", "z", "intensity"};
  for (uint32_t k = 0; k < 4; ++k) {
    sensor_msgs::msg::dds_::PointField_ f;
    f.name(names[k]);
    f.offset(4 * k);
    f.datatype(7);  // FLOAT32
    f.count(1);
    m.fields().push_back(f);
  }
  m.point_step(16);
  m.row_step(16 * m.width());
  m.is_dense(true);
  m.data().resize(m.row_step());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const float v[4] = {cloud.xyz[i].x(), cloud.xyz[i].y(), cloud.xyz[i].z(),
                        cloud.intensity.empty() ? 0.f : cloud.intensity[i]};
    std::memcpy(m.data().data() + 16 * i, v, sizeof v);
  }
  return m;
}

TEST(ServerProcess, Ros2RobotWithOdometryGetsItsTrackedPose) {
  const World& w = world();
  const int domain = reloc::test::test_domain();
  const fs::path dir = reloc::test::make_temp_dir("ros2_odometry");
  auto server = start_server(domain, dir / "server.log",
                             {"--scene-bundle", w.scene.string(), "--ros2-robot", "rover=town", "--ros2-odometry",
                              "odom", "--track-relocalize-after", "1000", "--track-lost-after", "1000"});
  EXPECT_NE(server->log().find("tracked with its odometry on /rover/odom"), std::string::npos) << server->log();
  namespace geom = geometry_msgs::msg::dds_;
  namespace diag = diagnostic_msgs::msg::dds_;
  rdds::DdsConfig cfg;
  cfg.domain = domain;
  rdds::Participant node(cfg, "test/rover");
  auto* points =
      node.writer(node.topic<sensor_msgs::msg::dds_::PointCloud2_PubSubType>("rt/rover/points"), "ros2_pose_writer");
  auto* odom = node.writer(node.topic<nav_msgs::msg::dds_::Odometry_PubSubType>("rt/rover/odom"), "ros2_pose_writer");
  auto* tracked = node.reader(node.topic<geom::PoseWithCovarianceStamped_PubSubType>("rt/rover/reloc/tracked_pose"),
                              "ros2_points_reader");
  auto* diagnostics = node.reader(node.topic<diag::DiagnosticArray_PubSubType>("rt/diagnostics"), "ros2_points_reader");
  for (int i = 0; i < 200; ++i) {  // both of the server's readers matched
    eprosima::fastdds::dds::PublicationMatchedStatus a, b;
    points->get_publication_matched_status(a);
    odom->get_publication_matched_status(b);
    if (a.current_count > 0 && b.current_count > 0) break;
    std::this_thread::sleep_for(50ms);
  }
  const reloc::Sequence seq = reloc::load_dataset(w.data.string()).sequences.at(0);
  // The last cloud's odometry jumps 1 km (an odometry reset): that cloud is served all the same,
  // and the track takes it without motion.
  const int clouds = 7, jump = 6;
  std::map<int32_t, Eigen::Vector3d> poses;  // by stamp
  const auto take_tracked = [&] {
    geom::PoseWithCovarianceStamped_ p;
    eprosima::fastdds::dds::SampleInfo info;
    while (tracked->take_next_sample(&p, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK)
      if (info.valid_data) {
        const auto& t = p.pose().pose().position();
        poses[p.header().stamp().sec()] = Eigen::Vector3d(t.x(), t.y(), t.z());
        EXPECT_EQ(p.header().frame_id(), "map");
        EXPECT_GE(p.pose().covariance()[0], 0.0);
      }
  };
  std::map<int32_t, std::map<std::string, std::string>> diag_values;
  for (int i = 0; i < clouds; ++i) {
    // The odometry node: 0.5 m forward per cloud (the scans are the same cloud's; the track's
    // motion is the odometry's, not the scans').
    nav_msgs::msg::dds_::Odometry_ o;
    o.pose().pose().orientation().w(1.0);
    o.pose().pose().position().x(i == jump ? 1000.0 : 0.5 * i);
    for (int k = 0; k < 3; ++k) {
      odom->write(&o);
      std::this_thread::sleep_for(20ms);
    }
    auto cloud = to_pointcloud2(seq.scan(static_cast<std::size_t>(i) % seq.size()), 1000 + i);
    ASSERT_TRUE(points->write(&cloud));
    // Its answer (the diagnostic comes after the tracked pose) before the next cloud.
    const auto until = std::chrono::steady_clock::now() + 20s;
    while (!diag_values.count(1000 + i) && std::chrono::steady_clock::now() < until) {
      take_tracked();
      diag::DiagnosticArray_ d;
      eprosima::fastdds::dds::SampleInfo info;
      while (diagnostics->take_next_sample(&d, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK)
        if (info.valid_data)
          for (const auto& st : d.status()) {
            std::map<std::string, std::string> kv;
            for (const auto& v : st.values()) kv[v.key()] = v.value();
            if (kv.count("stamp_sec")) diag_values[std::stoi(kv["stamp_sec"])] = kv;
          }
      std::this_thread::sleep_for(10ms);
    }
    ASSERT_TRUE(diag_values.count(1000 + i)) << "no answer to cloud " << i << "\n" << server->log();
  }
  // Tracked poses and diagnostics travel on separate topics: a pose may come after its diagnostic.
  const auto all_poses_in = [&] {
    for (int i = 0; i < clouds; ++i)
      if (diag_values[1000 + i]["tracked_pose_published"] == "true" && !poses.count(1000 + i)) return false;
    return true;
  };
  for (const auto until = std::chrono::steady_clock::now() + 10s;
       !all_poses_in() && std::chrono::steady_clock::now() < until;) {
    take_tracked();
    std::this_thread::sleep_for(10ms);
  }
  // The first fix starts the track (from the scan alone); every later cloud moves it by its motion.
  int first_fix = -1, coasted = 0;
  for (int i = 0; i < clouds; ++i) {
    auto& kv = diag_values[1000 + i];
    ASSERT_TRUE(kv.count("track_state")) << "cloud " << i << " was not tracked";
    EXPECT_EQ(kv["tracked_pose_published"] == "true", poses.count(1000 + i) == 1) << "cloud " << i;
    if (first_fix < 0) {
      EXPECT_EQ(kv["track_motion_used"], "false") << "cloud " << i;
      if (poses.count(1000 + i)) first_fix = i;
      continue;
    }
    EXPECT_NE(kv["status"], "bad_input") << "cloud " << i;
    if (i == jump) {  // no motion: the track starts again from this cloud
      EXPECT_EQ(kv["track_motion_used"], "false");
      EXPECT_TRUE(kv["track_state"] == "global" || kv["track_state"] == "none") << kv["track_state"];
      continue;
    }
    EXPECT_EQ(kv["track_motion_used"], "true") << "cloud " << i;
    EXPECT_EQ(kv["track_state"], "tracking") << "cloud " << i;
    // Coasting (the random model's scan not fused): the track moves by the odometry.
    if (poses.count(1000 + i) && poses.count(999 + i) && kv["track_scan_used"] == "false") {
      EXPECT_NEAR((poses[1000 + i] - poses[999 + i]).norm(), 0.5, 0.05) << "cloud " << i;
      ++coasted;
    }
  }
  ASSERT_GE(first_fix, 0) << "no cloud gave the track a pose\n" << server->log();
  EXPECT_GE(static_cast<int>(poses.size()), clouds - first_fix - 1) << server->log();  // all but the restart, maybe
  std::cout << poses.size() << " tracked poses of " << clouds << " clouds, " << coasted << " steps on odometry alone\n";
}

// reloc_client live --odometry-topic: a robot's ROS 2 odometry (nav_msgs/Odometry, published here
// as a ROS 2 node would) goes with each revolution of its Velodyne stream (UDP packets sent here),
// and the server tracks it from the operator's initial pose.
TEST(ServerProcess, LiveRobotSendsItsOdometryTopicWithEachRevolution) {
  const World& w = world();
  const int domain = reloc::test::test_domain();
  const fs::path dir = reloc::test::make_temp_dir("live_odometry");
  auto server = start_server(
      domain, dir / "server.log",
      {"--scene-bundle", w.scene.string(), "--track-relocalize-after", "1000", "--track-lost-after", "1000"});
  // A free UDP port for the sensor stream.
  int port = 0;
  {
    const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0);
    socklen_t len = sizeof(a);
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    port = ntohs(a.sin_port);
    ::close(fd);
  }
  const fs::path track_csv = dir / "track.csv";
  Process live({bin("client/reloc_client"),
                "live",
                "--velodyne-port",
                std::to_string(port),
                "--scene",
                "town",
                "--robot-id",
                "robot_live",
                "--domain",
                std::to_string(domain),
                "--odometry-topic",
                "/robot_live/odom",
                "--initial-pose",
                "1,2,0,0,0,0",
                "--track-out",
                track_csv.string(),
                "--out",
                (dir / "live.csv").string(),
                "--max-in-flight",
                "1"},
               (dir / "live.log").string());
  ASSERT_TRUE(live.wait_for_log("listening for Velodyne packets", 60)) << live.log();

  // The robot's odometry node: 50 Hz, 0.5 m forward per revolution.
  rdds::DdsConfig cfg;
  cfg.domain = domain;
  rdds::Participant node(cfg, "test/odometry_node");
  auto* topic = node.topic<nav_msgs::msg::dds_::Odometry_PubSubType>("rt/robot_live/odom");
  auto* writer = node.writer(topic, "ros2_pose_writer");
  std::atomic<int> revolution{0};
  std::atomic<bool> stop{false};
  std::thread odometry([&] {
    nav_msgs::msg::dds_::Odometry_ m;
    m.child_frame_id("base_link");
    m.pose().pose().orientation().w(1.0);
    while (!stop) {
      m.pose().pose().position().x(0.5 * revolution.load());
      writer->write(&m);
      std::this_thread::sleep_for(20ms);
    }
  });
  const int udp = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(static_cast<uint16_t>(port));
  to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  // A street-like ring: every channel returns at 8-20 m depending on the azimuth.
  const auto distance = [](int blk, int c) -> uint16_t { return static_cast<uint16_t>(4000 + 200 * ((blk + c) % 31)); };
  {  // the client's odometry reader matched (it exists once the client listens)
    eprosima::fastdds::dds::PublicationMatchedStatus st;
    const auto until = std::chrono::steady_clock::now() + 10s;
    while (writer->get_publication_matched_status(st) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK &&
           st.current_count < 1 && std::chrono::steady_clock::now() < until)
      std::this_thread::sleep_for(10ms);
    ASSERT_GE(st.current_count, 1) << live.log();
  }
  const int revolutions = 6;
  for (int r = 0; r <= revolutions; ++r) {
    revolution = r;
    std::this_thread::sleep_for(100ms);  // the odometry of this revolution arrives first
    for (int az = 0; az < 36000; az += 12 * 100) {
      const auto pkt = reloc::test::make_velodyne_packet(0x21, az, 100, distance);
      ::sendto(udp, pkt.data(), pkt.size(), 0, reinterpret_cast<sockaddr*>(&to), sizeof(to));
      std::this_thread::sleep_for(1ms);
    }
    std::this_thread::sleep_for(400ms);  // the client answers the revolution before the next
  }
  ::close(udp);
  live.signal(SIGINT);
  EXPECT_EQ(live.wait(60), 0) << live.log();
  stop = true;
  odometry.join();

  std::ifstream in(track_csv);
  std::string line;
  std::getline(in, line);
  std::vector<std::vector<std::string>> rows;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
    ASSERT_EQ(cells.size(), 17u) << line;
    rows.push_back(cells);
  }
  ASSERT_GE(rows.size(), 4u) << live.log();
  int with_motion = 0;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i][3], "tracking") << "revolution " << i << ": " << live.log();
    with_motion += rows[i][13] == "1";
  }
  EXPECT_EQ(rows[0][13], "0");  // the initial pose, no motion yet
  EXPECT_NEAR(std::stod(rows[0][4]), 1.0, 0.5);
  // Coasting (no random-model scan fused): the track moves by the odometry, 0.5 m per revolution.
  for (std::size_t i = 1; i < rows.size(); ++i)
    if (rows[i][11] == "0" && rows[i - 1][11] == "0" && rows[i][13] == "1") {
      EXPECT_NEAR(std::stod(rows[i][4]) - std::stod(rows[i - 1][4]), 0.5, 0.1) << "revolution " << i;
    }
  EXPECT_GE(with_motion, static_cast<int>(rows.size()) - 2) << live.log();
  EXPECT_NE(live.log().find("odometry: "), std::string::npos);
}
