// Hostile and malformed ScanRequests sent over DDS to a real reloc_server: each gets its status
// and a message naming the problem, good requests in between keep succeeding, and the server's
// memory stays bounded. (tests/dds/server_test.cpp checks a shorter list during a replay.)
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "rel_util.hpp"

using namespace reloc;
using namespace reloc::test;
using msg::ReplyStatus;

namespace {

constexpr uint32_t kMaxPoints = 300000;

struct Case {
  std::string name;
  msg::ScanRequest request;
  ReplyStatus expect;
  std::string message;  // substring of the reply message
};

msg::ScanRequest good_request(float voxel) {
  msg::ScanRequest r;
  r.scene("town");
  r.frame_id("lidar");
  reloc::dds::fill_scan_points(synthetic_scan(), voxel, false, r);
  return r;
}

bool answered(ReplyStatus s) { return s == msg::STATUS_OK || s == msg::STATUS_LOW_CONFIDENCE; }

std::vector<Case> hostile_cases() {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  const msg::ScanRequest raw = good_request(0.f), vox = good_request(0.25f);
  std::vector<Case> v;
  auto add = [&](std::string name, msg::ScanRequest r, ReplyStatus s, std::string m) {
    v.push_back({std::move(name), std::move(r), s, std::move(m)});
  };
  auto with_points = [&](std::size_t n, float value) {
    msg::ScanRequest r = raw;
    r.points().assign(n * 3, value);
    r.num_points(static_cast<uint32_t>(n));
    return r;
  };
  add("empty scan", with_points(0, 1.f), msg::STATUS_BAD_INPUT, "empty scan");
  add("one point", with_points(1, 1.f), msg::STATUS_BAD_INPUT, "too few points");
  add("99 points", with_points(99, 1.f), msg::STATUS_BAD_INPUT, "too few points");
  {
    auto r = raw;
    r.num_points(10'000'000);
    add("10M declared", r, msg::STATUS_BAD_INPUT, "too many points");
  }
  {
    auto r = raw;
    r.num_points(0xffffffffu);
    add("2^32-1 declared", r, msg::STATUS_BAD_INPUT, "too many points");
  }
  add("cap+1 actual", with_points(kMaxPoints + 1, 1.f), msg::STATUS_BAD_INPUT, "too many points");
  add("all NaN", with_points(5000, nan), msg::STATUS_BAD_INPUT, "non-finite");
  {
    auto r = raw;
    r.points()[300] = inf;
    add("+Inf", r, msg::STATUS_BAD_INPUT, "non-finite");
  }
  {
    auto r = raw;
    r.points().back() = -inf;
    add("-Inf last", r, msg::STATUS_BAD_INPUT, "non-finite");
  }
  {
    auto r = raw;
    for (auto& f : r.points()) f *= 1e29f;
    add("1e30 coordinates", r, msg::STATUS_BAD_INPUT, "absurd coordinate");
  }
  {
    auto r = raw;
    r.points()[7] = 10001.f;
    add("just beyond 1e4 m", r, msg::STATUS_BAD_INPUT, "absurd coordinate");
  }
  add("all points identical", with_points(5000, 3.f), msg::STATUS_BAD_INPUT, "too few voxels");
  {
    auto r = raw;
    r.scene("atlantis");
    add("unknown scene", r, msg::STATUS_UNKNOWN_SCENE, "unknown scene");
  }
  {
    auto r = raw;
    r.scene("../models/town");
    add("path in scene name", r, msg::STATUS_UNKNOWN_SCENE, "unknown scene");
  }
  {
    auto r = raw;
    r.scene("");
    add("empty scene name", r, msg::STATUS_BAD_INPUT, "empty scene name");
  }
  {
    auto r = raw;
    r.scene(std::string(129, 's'));
    add("129-char scene name", r, msg::STATUS_BAD_INPUT, "scene name of 129");
  }
  {
    auto r = raw;
    r.scene(std::string(1 << 20, 'x'));
    add("1 MB scene name", r, msg::STATUS_BAD_INPUT, "scene name of 1048576");
  }
  {
    auto r = raw;
    r.layout(static_cast<msg::PointLayout>(7));
    add("layout 7", r, msg::STATUS_BAD_INPUT, "unknown point layout");
  }
  {
    auto r = raw;
    r.layout(static_cast<msg::PointLayout>(-1));
    add("layout -1", r, msg::STATUS_BAD_INPUT, "unknown point layout");
  }
  {
    auto r = raw;
    r.points().pop_back();
    add("length not a multiple of 3", r, msg::STATUS_BAD_INPUT, "inconsistent");
  }
  {
    auto r = raw;
    r.num_points(r.num_points() - 1);
    add("num_points off by one", r, msg::STATUS_BAD_INPUT, "inconsistent");
  }
  {
    auto r = raw;
    r.layout(msg::LAYOUT_XYZI_F32);
    add("XYZ data as XYZI", r, msg::STATUS_BAD_INPUT, "inconsistent");
  }
  {
    auto r = vox;
    r.voxel_size(0.5f);
    add("wrong voxel size", r, msg::STATUS_BAD_INPUT, "voxel size mismatch");
  }
  {
    auto r = vox;
    r.voxel_size(-0.25f);
    add("negative voxel size", r, msg::STATUS_BAD_INPUT, "voxel_size");
  }
  {
    auto r = vox;
    r.voxel_size(nan);
    add("NaN voxel size", r, msg::STATUS_BAD_INPUT, "voxel_size");
  }
  {
    auto r = vox;
    r.voxel_size(0.f);
    add("voxel layout, size 0", r, msg::STATUS_BAD_INPUT, "voxel_size");
  }
  {
    auto r = raw;
    r.voxel_size(0.25f);
    add("raw layout with a voxel size", r, msg::STATUS_BAD_INPUT, "must declare voxel_size 0");
  }
  {
    auto r = raw;
    r.frame_id(std::string(1 << 20, 'f'));
    add("1 MB frame_id", r, msg::STATUS_BAD_INPUT, "frame_id of 1048576 characters (max 256)");
  }
  return v;
}

}  // namespace

TEST(BadInput, EveryHostileRequestGetsItsStatusAndTheServerKeepsServing) {
  const int domain = test_domain();
  const fs::path dir = make_temp_dir("bad_input");
  Process server(server_args(domain, {"--max-points", std::to_string(kMaxPoints)}), (dir / "server.log").string());
  ASSERT_TRUE(server.wait_for_log("ready", 90)) << server.log();
  reloc::dds::DdsConfig cfg;
  cfg.domain = domain;
  RawRobot robot(cfg, "robot_hostile");
  ASSERT_TRUE(robot.sync(30));

  uint64_t id = 1;
  const msg::ScanRequest good = good_request(0.25f);
  auto send_good = [&](const std::string& after) {
    msg::ScanRequest r = good;
    r.request_id(id);
    ASSERT_TRUE(robot.write(r));
    auto rep = robot.replies(id++, 1, 60);
    ASSERT_EQ(rep.size(), 1u) << "good request after '" << after << "'";
    EXPECT_TRUE(answered(rep[0].status())) << after << ": " << rep[0].message();
  };
  // Warm-up, then the baseline memory.
  for (int i = 0; i < 3; ++i) send_good("warm-up");
  const long rss0 = rss_kib(server.pid());
  ASSERT_GT(rss0, 0);
  long rss_max = rss0;

  const auto cases = hostile_cases();
  ASSERT_GE(cases.size(), 20u);
  for (const Case& c : cases) {
    msg::ScanRequest r = c.request;
    r.request_id(id);
    ASSERT_TRUE(robot.write(r)) << c.name;
    auto rep = robot.replies(id++, 1, 60);
    ASSERT_EQ(rep.size(), 1u) << c.name << ": exactly one reply expected\n" << server.log();
    EXPECT_EQ(rep[0].status(), c.expect) << c.name << ": " << reloc::dds::status_name(rep[0].status()) << " "
                                         << rep[0].message();
    EXPECT_NE(rep[0].message().find(c.message), std::string::npos)
        << c.name << ": message '" << rep[0].message() << "' lacks '" << c.message << "'";
    EXPECT_LE(rep[0].scene().size(), 128u) << c.name << ": hostile scene names are not echoed whole";
    send_good(c.name);
    rss_max = std::max(rss_max, rss_kib(server.pid()));
  }

  // Duplicates: the same id twice -> one answer, one STATUS_DUPLICATE.
  {
    msg::ScanRequest r = good;
    r.request_id(id);
    ASSERT_TRUE(robot.write(r));
    ASSERT_TRUE(robot.write(r));
    auto rep = robot.replies(id++, 2, 60);
    ASSERT_EQ(rep.size(), 2u);
    int dup = 0, ok = 0;
    for (const auto& x : rep) {
      dup += x.status() == msg::STATUS_DUPLICATE;
      ok += answered(x.status());
    }
    EXPECT_EQ(dup, 1);
    EXPECT_EQ(ok, 1);
  }
  // Replays of ids answered long ago (the first warm-up, a hostile one): duplicates, not re-run.
  for (uint64_t old : {uint64_t{1}, uint64_t{5}}) {
    msg::ScanRequest r = good;
    r.request_id(old);
    ASSERT_TRUE(robot.write(r));
    auto rep = robot.replies(old, 2, 30);
    ASSERT_EQ(rep.size(), 2u) << "replayed id " << old;
    EXPECT_EQ(rep[1].status(), msg::STATUS_DUPLICATE) << rep[1].message();
    EXPECT_NE(rep[1].message().find("already received"), std::string::npos);
  }
  // Extreme ids are ordinary ids.
  for (uint64_t extreme : {uint64_t{0}, std::numeric_limits<uint64_t>::max()}) {
    msg::ScanRequest r = good;
    r.request_id(extreme);
    ASSERT_TRUE(robot.write(r));
    auto rep = robot.replies(extreme, 1, 60);
    ASSERT_EQ(rep.size(), 1u);
    EXPECT_TRUE(answered(rep[0].status())) << rep[0].message();
  }
  // Only validated requests are remembered: a refused request's id is free for its corrected retry.
  {
    msg::ScanRequest r = good;
    r.scene("");
    r.request_id(id);
    ASSERT_TRUE(robot.write(r));
    auto refused = robot.replies(id, 1, 60);
    ASSERT_EQ(refused.size(), 1u);
    EXPECT_EQ(refused[0].status(), msg::STATUS_BAD_INPUT) << refused[0].message();
    r.scene("town");
    ASSERT_TRUE(robot.write(r));
    auto retried = robot.replies(id++, 2, 60);
    ASSERT_EQ(retried.size(), 2u);
    EXPECT_TRUE(answered(retried[1].status()))
        << reloc::dds::status_name(retried[1].status()) << " " << retried[1].message();
  }
  send_good("duplicates");
  EXPECT_EQ(robot.foreign(), 0u);  // before another robot's replies (below) reach this reader
  // A robot id beyond the limit: refused by name before the server remembers it anywhere.
  {
    RawRobot long_id(cfg, std::string(129, 'r'));
    ASSERT_TRUE(long_id.wait_matched(30));
    msg::ScanRequest r = good;
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    std::vector<msg::PoseReply> rep;
    // No probe works for this robot (probes are refused the same way): re-send new ids until one
    // is answered, so a reply lost to discovery order cannot fail the check.
    for (uint64_t k = 1; rep.empty() && std::chrono::steady_clock::now() < end; ++k) {
      r.request_id(k);
      ASSERT_TRUE(long_id.write(r));
      rep = long_id.replies(k, 1, 0.5);
    }
    ASSERT_EQ(rep.size(), 1u) << "no reply for a 129-character robot id";
    EXPECT_EQ(rep[0].status(), msg::STATUS_BAD_INPUT) << rep[0].message();
    EXPECT_NE(rep[0].message().find("robot id of 129 characters (max 128)"), std::string::npos) << rep[0].message();
    EXPECT_EQ(long_id.foreign(), 0u);
  }
  // The cap+1 case carries 3.6 MB; a few of those buffered may stay, unbounded growth may not.
  const long growth_mib = (rss_max - rss0) / 1024;
  RecordProperty("rss_start_kib", std::to_string(rss0));
  RecordProperty("rss_max_kib", std::to_string(rss_max));
  std::printf("server RSS: start %ld KiB, max %ld KiB (+%ld MiB) over %zu hostile cases\n", rss0, rss_max, growth_mib,
              cases.size());
  EXPECT_LT(growth_mib, 150) << "server memory grew by " << growth_mib << " MiB";
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(30), 0) << server.log();
}

// 10 M points actually on the wire (120 MB): the DDS layer has to take the sample in before the
// server can look at it, so this measures what such a request costs. It must be answered
// bad_input within a deadline, and the server must survive it and keep serving.
TEST(BadInput, TenMillionActualPointsAreRejectedAndTheServerSurvives) {
  const int domain = test_domain();
  const fs::path dir = make_temp_dir("bad_input_10m");
  Process server(server_args(domain, {"--max-points", std::to_string(kMaxPoints)}), (dir / "server.log").string());
  ASSERT_TRUE(server.wait_for_log("ready", 90)) << server.log();
  reloc::dds::DdsConfig cfg;
  cfg.domain = domain;
  RawRobot robot(cfg, "robot_huge");
  ASSERT_TRUE(robot.sync(30));
  const long rss0 = rss_kib(server.pid());
  msg::ScanRequest r = good_request(0.f);
  r.points().assign(30'000'000, 1.f);
  r.num_points(10'000'000);
  r.request_id(1);
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(robot.write(r));
  r.points().clear();
  r.points().shrink_to_fit();
  const std::vector<msg::PoseReply> rep = robot.replies(1, 1, 60);
  const double reply_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const long rss1 = rss_kib(server.pid());
  std::printf("10M-point request: replies %zu after %.1f s, server RSS %ld -> %ld KiB\n", rep.size(), reply_s, rss0,
              rss1);
  ASSERT_EQ(rep.size(), 1u) << "no reply within 60 s\n" << server.log();
  EXPECT_EQ(rep[0].status(), msg::STATUS_BAD_INPUT) << reloc::dds::status_name(rep[0].status());
  EXPECT_NE(rep[0].message().find("too many points: 10000000"), std::string::npos) << rep[0].message();
  // Whatever DDS did with it, the server is alive and answers the next good request.
  msg::ScanRequest g = good_request(0.25f);
  g.request_id(2);
  ASSERT_TRUE(robot.write(g));
  auto ok = robot.replies(2, 1, 60);
  ASSERT_EQ(ok.size(), 1u) << server.log();
  EXPECT_TRUE(answered(ok[0].status())) << ok[0].message();
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(30), 0) << server.log();
}
