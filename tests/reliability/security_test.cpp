// DDS Security end to end with the PKI scripts/make-pki writes: an authenticated robot localizes;
// participants without a fleet certificate discover and receive nothing; a robot cannot open a
// training-job writer, and only the trainer a ModelReady writer; a loopback capture of a secure exchange holds none of its plaintext (root
// only: without it the binary exits 77, which ctest reports as skipped).
#include <TrainingPubSubTypes.h>
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <linux/if_packet.h>
#include <net/ethernet.h>
#include <net/if.h>
#include <sys/socket.h>

#include <atomic>
#include <cstring>

#include "rel_util.hpp"
#include "reloc/client/client.hpp"

using namespace reloc;
using namespace reloc::test;

namespace {

struct Pki {
  fs::path fleet, rogue;
};
// The fleet PKI, and a second PKI whose CA the fleet does not trust (same participant names).
const Pki& pki() {
  static Pki made = [] {
    Pki p;
    const fs::path d = make_temp_dir("pki");
    p.fleet = d / "fleet";
    p.rogue = d / "rogue";
    const std::string script = (fs::path(env_or("RELOC_SOURCE_DIR", ".")) / "scripts/make-pki").string();
    for (const auto& out : {p.fleet, p.rogue}) {
      Process mk({"/bin/bash", script, "--out", out.string(), "--robots", "robot1,robot2", "--servers", "rel_server",
                  "--trainers", "trainer", "--operators", "operator"},
                 (d / (out.filename().string() + ".log")).string());
      if (mk.wait(60) != 0) ADD_FAILURE() << "make-pki failed:\n" << mk.log();
    }
    return p;
  }();
  return made;
}

reloc::dds::DdsConfig secure(int domain, const fs::path& dir, const std::string& identity) {
  reloc::dds::DdsConfig c;
  c.domain = domain;
  c.profile = "udp";  // no SHM: everything crosses the loopback interface (the capture sees it)
  c.security.dir = dir.string();
  c.security.identity = identity;
  return c;
}

std::vector<std::string> secure_server_args(int domain) {
  return server_args(
      domain, {"--dds-profile", "udp", "--security-dir", pki().fleet.string(), "--security-identity", "rel_server"});
}

client::ClientOptions client_opts(reloc::dds::DdsConfig c, const std::string& robot, double timeout = 60) {
  client::ClientOptions o;
  o.dds = std::move(c);
  o.robot_id = robot;
  o.timeout_s = timeout;
  o.retry_interval_s = 0;
  return o;
}

// Every frame on the loopback interface while alive (root only: AF_PACKET).
class LoopbackCapture {
 public:
  LoopbackCapture() {
    fd_ = ::socket(AF_PACKET, SOCK_RAW, htons(ETH_P_ALL));
    if (fd_ < 0) return;
    sockaddr_ll addr{};
    addr.sll_family = AF_PACKET;
    addr.sll_protocol = htons(ETH_P_ALL);
    addr.sll_ifindex = static_cast<int>(if_nametoindex("lo"));
    timeval tv{0, 100000};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
      ::close(fd_);
      fd_ = -1;
      return;
    }
    thread_ = std::thread([this] {
      std::vector<char> buf(1 << 17);
      while (!stop_) {
        const ssize_t n = ::recv(fd_, buf.data(), buf.size(), 0);
        if (n > 0) append(buf.data(), n);
      }
    });
  }
  ~LoopbackCapture() { finish(); }
  bool ok() const { return fd_ >= 0; }
  // Everything captured so far: a frame is queued here as it crosses loopback, before the
  // receiving socket sees it, so once a reply has arrived its frames are in, read or not.
  const std::string& finish() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (fd_ >= 0) {
      std::vector<char> buf(1 << 17);
      ssize_t n;
      while ((n = ::recv(fd_, buf.data(), buf.size(), MSG_DONTWAIT)) > 0) append(buf.data(), n);
      ::close(fd_);
    }
    fd_ = -1;
    return bytes_;
  }

 private:
  void append(const char* data, ssize_t n) {
    if (bytes_.size() < (256u << 20)) bytes_.append(data, static_cast<std::size_t>(n));
  }
  int fd_ = -1;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  std::string bytes_;
};

// Localizes with a marker in frame_id, scan after scan until a reply carries a position that is
// not all zeros (no pose gives exact zeros, and 24 zero bytes are everywhere on a wire); returns
// that position's bytes, empty when none did. Deterministic: the same model gives the same one.
std::string localize_with_marker(client::Client& c, const std::string& marker) {
  for (unsigned seed = 7; seed < 17; ++seed) {
    msg::ScanRequest r;
    r.scene("town");
    r.frame_id(marker);
    reloc::dds::fill_scan_points(synthetic_scan(20000, seed), 0.25f, false, r);
    auto res = c.send(r).get();
    EXPECT_TRUE(res.replied) << res.status << " " << res.message;
    if (!res.replied) return {};
    const Eigen::Vector3d t = res.result.solve.T_world_lidar.translation();
    if (t.isZero(0)) continue;
    double pos[3] = {t.x(), t.y(), t.z()};
    return std::string(reinterpret_cast<const char*>(pos), sizeof(pos));
  }
  return {};
}

}  // namespace

TEST(Security, AuthenticatedRobotLocalizesAndIntrudersSeeNothing) {
  const int domain = test_domain();
  const fs::path dir = make_temp_dir("sec_auth");
  Process server(secure_server_args(domain), (dir / "server.log").string());
  ASSERT_TRUE(server.wait_for_log("ready", 90)) << server.log();
  ASSERT_NE(server.log().find("DDS Security on"), std::string::npos) << server.log();

  client::Client robot(client_opts(secure(domain, pki().fleet, "robot1"), "robot1"));
  ASSERT_TRUE(robot.wait_for_scene("town", 30)) << server.log();
  auto res = robot.localize(synthetic_scan(), "town").get();
  ASSERT_TRUE(res.replied) << res.status;
  EXPECT_TRUE(res.code == msg::STATUS_OK || res.code == msg::STATUS_LOW_CONFIDENCE) << res.message;

  // No security at all, and a certificate from a CA the fleet does not trust: neither discovers
  // the server nor receives a reply, while robot1 keeps localizing.
  reloc::dds::DdsConfig plain;
  plain.domain = domain;
  plain.profile = "udp";
  client::Client outsider(client_opts(plain, "robot1", 3));
  client::Client rogue(client_opts(secure(domain, pki().rogue, "robot2"), "robot1", 3));
  RawRobot eavesdropper(plain, "robot1");  // reads every pose reply it can get
  std::vector<uint64_t> answered_ids;
  for (int i = 0; i < 3; ++i) {
    auto again = robot.localize(synthetic_scan(2000 + 5000 * i, static_cast<unsigned>(i)), "town").get();
    EXPECT_TRUE(again.replied) << again.status;
    if (again.replied) answered_ids.push_back(again.request_id);
  }
  ASSERT_EQ(answered_ids.size(), 3u);
  EXPECT_FALSE(outsider.wait_for_scene("town", 2));
  EXPECT_FALSE(rogue.wait_for_scene("town", 2));
  EXPECT_FALSE(outsider.wait_for_server(0.5));
  EXPECT_FALSE(rogue.wait_for_server(0.5));
  msg::ScanRequest probe;
  probe.scene("town");
  reloc::dds::fill_scan_points(synthetic_scan(), 0.f, false, probe);
  EXPECT_EQ(outsider.send(probe).get().status, "timeout");
  EXPECT_EQ(rogue.send(probe).get().status, "timeout");
  // The replies robot1 did get, by their ids: none reached the eavesdropper, nor anything else.
  for (uint64_t id : answered_ids) EXPECT_TRUE(eavesdropper.replies(id, 1, 0.2).empty()) << "reply " << id;
  EXPECT_EQ(eavesdropper.received(), 0u);
  EXPECT_EQ(eavesdropper.foreign(), 0u);
  EXPECT_FALSE(eavesdropper.wait_matched(0.5));
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(30), 0) << server.log();
}

TEST(Security, OnlyOperatorsMayOpenTrainingJobWriters) {
  const int domain = test_domain();
  reloc::dds::Participant robot(secure(domain, pki().fleet, "robot1"), "robot1");
  // Access control refuses the topic (or the writer) locally: no job can leave the robot.
  EXPECT_THROW(
      {
        auto* t = robot.topic<msg::TrainJobRequestPubSubType>(reloc::dds::kTrainJobRequestTopic);
        robot.writer(t, reloc::dds::kRequestWriterQos);
      },
      std::exception);
  reloc::dds::Participant op(secure(domain, pki().fleet, "operator"), "operator");
  auto* t = op.topic<msg::TrainJobRequestPubSubType>(reloc::dds::kTrainJobRequestTopic);
  EXPECT_NO_THROW(op.writer(t, reloc::dds::kRequestWriterQos));
  // A robot may still do its own job.
  auto* s = robot.topic<msg::ScanRequestPubSubType>(reloc::dds::kScanRequestTopic);
  EXPECT_NO_THROW(robot.writer(s, reloc::dds::kRequestWriterQos));
}

// ModelReady loads a bundle on every server that reads it: only the trainer identity may write one.
TEST(Security, OnlyTheTrainerMayAnnounceModels) {
  const int domain = test_domain();
  for (const char* who : {"robot1", "rel_server", "operator"}) {
    reloc::dds::Participant p(secure(domain, pki().fleet, who), who);
    EXPECT_THROW(
        {
          auto* t = p.topic<msg::ModelReadyPubSubType>(reloc::dds::kModelReadyTopic);
          p.writer(t, reloc::dds::kEventWriterQos);
        },
        std::exception)
        << who << " may announce a model";
  }
  reloc::dds::Participant trainer(secure(domain, pki().fleet, "trainer"), "trainer");
  auto* t = trainer.topic<msg::ModelReadyPubSubType>(reloc::dds::kModelReadyTopic);
  EXPECT_NO_THROW(trainer.writer(t, reloc::dds::kEventWriterQos));
}

TEST(Security, BadSecuritySettingsFailClearly) {
  reloc::dds::DdsConfig c = secure(test_domain(), pki().fleet, "../fleet/robot1");
  try {
    reloc::dds::Participant p(c, "x");
    ADD_FAILURE() << "an identity with a path was accepted";
  } catch (const reloc::dds::DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("bad DDS Security identity"), std::string::npos) << e.what();
  }
  c.security.identity = "nobody";
  try {
    reloc::dds::Participant p(c, "x");
    ADD_FAILURE() << "a missing identity was accepted";
  } catch (const reloc::dds::DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("nobody/cert.pem"), std::string::npos) << e.what();
  }
}

TEST(Security, LoopbackCaptureHoldsNoPlaintext) {
  const std::string marker = "RELOC-PLAINTEXT-MARKER-" + std::to_string(::getpid());
  auto run = [&](bool with_security, const fs::path& dir, int domain) {
    std::vector<std::string> args =
        with_security ? secure_server_args(domain) : server_args(domain, {"--dds-profile", "udp"});
    Process server(args, (dir / "server.log").string());
    EXPECT_TRUE(server.wait_for_log("ready", 90)) << server.log();
    reloc::dds::DdsConfig c = secure(domain, pki().fleet, "robot1");
    if (!with_security) c.security = {};
    client::Client robot(client_opts(c, "robot1"));
    EXPECT_TRUE(robot.wait_for_scene("town", 30));
    LoopbackCapture cap;
    if (!cap.ok()) return std::make_tuple(false, std::string(), std::string());
    std::string pos = localize_with_marker(robot, marker);
    std::string bytes = cap.finish();
    server.signal(SIGTERM);
    server.wait(30);
    return std::make_tuple(true, bytes, pos);
  };
  // Control: without security the marker and the pose are on the wire (the capture works).
  auto [ok_plain, plain, pos_plain] = run(false, make_temp_dir("sec_cap_plain"), test_domain(1));
  if (!ok_plain) GTEST_SKIP() << "AF_PACKET capture needs root / CAP_NET_RAW";
  ASSERT_FALSE(pos_plain.empty()) << "no scan gave a pose that is not all zeros";
  EXPECT_NE(plain.find(marker), std::string::npos) << plain.size() << " bytes captured";
  EXPECT_NE(plain.find(pos_plain), std::string::npos) << "the plaintext pose should be visible";
  auto [ok_sec, sec, pos_sec] = run(true, make_temp_dir("sec_cap"), test_domain(2));
  ASSERT_TRUE(ok_sec);
  ASSERT_FALSE(pos_sec.empty()) << "no scan gave a pose that is not all zeros";
  EXPECT_EQ(pos_sec, pos_plain) << "same model, same scans: the same pose";
  EXPECT_GT(sec.size(), 10000u) << "the secure exchange should have crossed loopback";
  EXPECT_EQ(sec.find(marker), std::string::npos) << "request plaintext on the wire";
  EXPECT_EQ(sec.find(pos_sec), std::string::npos) << "pose plaintext on the wire";
  EXPECT_EQ(sec.find("reloc/pose_reply"), std::string::npos) << "topic names leak via discovery";
}

// Skipped tests (the capture without root) exit 77, which ctest's SKIP_RETURN_CODE reports as
// skipped instead of counting a pass; failures keep their exit code.
int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  const int rc = RUN_ALL_TESTS();
  if (rc == 0 && ::testing::UnitTest::GetInstance()->skipped_test_count() > 0) return 77;
  return rc;
}
