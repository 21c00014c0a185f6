// The ROS 2 front against an independent DDS stack: the real reloc_server (Fast DDS) and a
// Cyclone DDS client (cyclone_ros2_client, no Fast DDS code) as separate processes on loopback in
// a private domain. Every scan of a test traversal gets exactly one diagnostic, every solved pose
// arrives once with the scan's stamp and the map frame, and equals the in-process Localizer's
// (< 1 mm, < 0.01 deg); a burst gets the native queue's 'overloaded' answers, never two answers
// for one cloud; each malformed cloud gets an ERROR diagnostic naming its fault.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>

#include "dds_test_util.hpp"
#include "reloc/io/dataset.hpp"
#include "reloc/models/localizer.hpp"

namespace fs = std::filesystem;
using reloc::test::Process;

namespace {

std::string bin(const std::string& rel) {
  return (fs::path(reloc::test::env_or("RELOC_BUILD_DIR", ".")) / rel).string();
}

void run(const std::vector<std::string>& args, const fs::path& log, double timeout_s) {
  Process p(args, log.string());
  const int rc = p.wait(timeout_s);
  ASSERT_EQ(rc, 0) << args[0] << ":\n" << p.log();
}

struct Row {
  std::string status;
  int level = -1, poses = 0;
  Eigen::Vector3d t;
  Eigen::Quaterniond q;
  std::string frame;
  long sec = 0;
  unsigned long nsec = 0;
  double cov_xx = 0;
};

// One run: models and a test traversal, the server with `ros2_args`, the Cyclone client as
// robot `ns` over `max_scans` scans; the client's answer file parsed.
struct InteropRun {
  fs::path dir, backbone, scene;
  reloc::Sequence seq;
  std::vector<Row> rows;
  std::vector<std::string> malformed;
  int burst_sent = 0, burst_answered = -1, burst_overloaded = -1, burst_dup = -1;
  std::string server_log;
};

void run_interop(const std::string& name, const std::vector<std::string>& ros2_args, const std::string& ns,
                 std::size_t max_scans, InteropRun& r) {
  r.dir = reloc::test::make_temp_dir(name);
  const fs::path& dir = r.dir;
  run({bin("tools/model/reloc_model"), "init", "--profile", "tiny", "--out", (dir / "models").string(), "--scene",
       "town", "--seed", "1"},
      dir / "init.log", 120);
  run({bin("tools/sim/reloc_sim"), "generate", "--preset", "tiny", "--out", (dir / "data").string(), "--train", "0",
       "--test", "1", "--scans", "8"},
      dir / "sim.log", 300);
  if (::testing::Test::HasFatalFailure()) return;
  r.backbone = dir / "models" / "backbone.safetensors";
  r.scene = dir / "models" / "town.safetensors";
  r.seq = reloc::load_dataset((dir / "data").string()).sequences.at(0);
  const int domain = reloc::test::test_domain();

  // Loopback only on both sides. Fast DDS announces its non-loopback addresses unless told
  // otherwise, which a loopback-only Cyclone cannot reach: the shipped udp profile with a
  // 127.0.0.1 whitelist.
  std::string xml;
  {
    std::ifstream f(fs::path(reloc::test::env_or("RELOC_SOURCE_DIR", ".")) / "dds/profiles/reloc_profiles.xml");
    std::stringstream ss;
    ss << f.rdbuf();
    xml = ss.str();
  }
  const std::string udp = "<type>UDPv4</type>";
  const auto at = xml.find(udp);
  ASSERT_NE(at, std::string::npos);
  xml.insert(at + udp.size(), "<interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>");
  std::ofstream(dir / "loopback_profiles.xml") << xml;

  std::vector<std::string> server_args = {bin("server/reloc_server"),
                                          "--backbone",
                                          r.backbone.string(),
                                          "--scene-bundle",
                                          r.scene.string(),
                                          "--domain",
                                          std::to_string(domain),
                                          "--dds-profiles-file",
                                          (dir / "loopback_profiles.xml").string(),
                                          "--dds-profile",
                                          "udp",
                                          "--server-id",
                                          "ros2_test",
                                          "--max-batch",
                                          "1",
                                          "--queue",
                                          "1",
                                          "--workers",
                                          "1",
                                          "--max-points",
                                          "300000",
                                          "--ros2-low-confidence-poses",
                                          "--log-level",
                                          "info"};
  server_args.insert(server_args.end(), ros2_args.begin(), ros2_args.end());
  Process server(server_args, (dir / "server.log").string());
  ASSERT_TRUE(server.wait_for_log("ready", 90)) << server.log();

  // Cyclone on loopback only, unicast discovery of the participants on 127.0.0.1.
  const std::string cyclone_uri =
      "<CycloneDDS><Domain><General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces>"
      "<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>"
      "<MaxAutoParticipantIndex>30</MaxAutoParticipantIndex><Peers><Peer address=\"127.0.0.1\"/></Peers>"
      "</Discovery></Domain></CycloneDDS>";
  setenv("CYCLONEDDS_URI", cyclone_uri.c_str(), 1);
  const fs::path out = dir / "answers.txt";
  Process client({bin("tests/ros2/cyclone_ros2_client"), std::to_string(domain), ns, (dir / "data").string(),
                  r.seq.name, std::to_string(std::min(max_scans, r.seq.size())), out.string(), "60"},
                 (dir / "client.log").string());
  const int rc = client.wait(240);
  unsetenv("CYCLONEDDS_URI");
  ASSERT_EQ(rc, 0) << client.log() << "\n--- server:\n" << server.log();

  std::ifstream in(out);
  for (std::string line; std::getline(in, line);) {
    std::istringstream ls(line);
    std::string kind;
    ls >> kind;
    if (kind == "scan") {
      Row row;
      std::size_t i;
      double qx, qy, qz, qw;
      std::string inliers;
      ls >> i >> row.status >> row.level >> row.poses >> row.t.x() >> row.t.y() >> row.t.z() >> qx >> qy >> qz >> qw >>
          row.frame >> row.sec >> row.nsec >> row.cov_xx >> inliers;
      ASSERT_EQ(i, r.rows.size());
      row.q = Eigen::Quaterniond(qw, qx, qy, qz);
      r.rows.push_back(row);
    } else if (kind == "burst") {
      std::string w;
      ls >> w >> r.burst_sent >> w >> r.burst_answered >> w >> r.burst_overloaded >> w >> r.burst_dup;
    } else if (kind == "malformed") {
      r.malformed.push_back(line);
    }
  }
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(30), 0) << server.log();
  r.server_log = server.log();
}

// Every row against the in-process Localizer: a pose exactly when it solves, equal to it.
void expect_poses_like_in_process(const InteropRun& run) {
  auto loc = reloc::Localizer::open(run.backbone.string());
  loc->load_scene(run.scene.string());
  int compared = 0;
  for (std::size_t i = 0; i < run.rows.size(); ++i) {
    const reloc::PointCloud cloud = run.seq.scan(i);
    const auto res = loc->localize({reloc::LocalizeQuery{"town", &cloud}}).at(0);
    const Row& r = run.rows[i];
    const bool solved = res.ok && res.solve.valid;
    ASSERT_EQ(r.poses, solved ? 1 : 0) << "scan " << i << " " << r.status << " " << res.error << res.solve.reason;
    if (!solved) continue;
    EXPECT_TRUE(r.status == "ok" || r.status == "low_confidence") << r.status;
    EXPECT_EQ(r.frame, "map");
    EXPECT_EQ(r.sec, 1700000000 + static_cast<long>(i));
    EXPECT_EQ(r.nsec, 123456789u);
    EXPECT_TRUE(std::isfinite(r.cov_xx) && r.cov_xx >= 0) << r.cov_xx;
    EXPECT_LT((r.t - res.solve.T_world_lidar.translation()).norm(), 1e-3) << "scan " << i;
    const double deg =
        Eigen::AngleAxisd(Eigen::Quaterniond(res.solve.T_world_lidar.rotation()).inverse() * r.q.normalized()).angle() *
        180.0 / M_PI;
    EXPECT_LT(deg, 0.01) << "scan " << i;
    ++compared;
  }
  EXPECT_GT(compared, 0) << "no scan solved: nothing compared";
  std::cout << "compared " << compared << " of " << run.rows.size() << " poses with the in-process Localizer\n";
}

TEST(Ros2Interop, CycloneClientLocalizesATraversalLikeTheNativePath) {
  InteropRun r;
  run_interop("ros2_interop", {"--ros2-robot", "rover=town"}, "rover", 1000, r);
  if (HasFatalFailure()) return;
  ASSERT_EQ(r.rows.size(), r.seq.size());
  expect_poses_like_in_process(r);
  if (HasFatalFailure()) return;
  const int burst_sent = r.burst_sent, burst_answered = r.burst_answered, burst_overloaded = r.burst_overloaded,
            burst_dup = r.burst_dup;
  const std::vector<std::string>& malformed = r.malformed;
  // The burst met the native queue (capacity 1, one worker): overloaded answers at once.
  EXPECT_EQ(burst_sent, 6);
  EXPECT_EQ(burst_dup, 0);
  EXPECT_GE(burst_overloaded, 1) << burst_answered << " answered";
  EXPECT_GT(burst_answered, burst_overloaded);

  const std::vector<std::pair<std::string, std::string>> faults = {
      {"missing_z", "missing field 'z'"},
      {"short_data", "row_step * height needs"},
      {"offset_outside_point_step", "outside point_step"},
      {"row_step_too_small", "row_step 4 < width * point_step"},
      {"unsupported_datatype", "unsupported datatype 42"},
      {"zero_width", "empty cloud"},
      {"zero_height", "empty cloud"},
      {"count_not_one", "field 'x' has count 3"},
      {"integer_coordinate", "must be FLOAT32 or FLOAT64"},
      {"duplicate_field", "field 'x' appears twice"},
      {"zero_point_step", "point_step 0 outside"},
      {"too_many_points", "exceeds the limit"}};
  ASSERT_EQ(malformed.size(), faults.size());
  for (std::size_t k = 0; k < faults.size(); ++k) {
    EXPECT_NE(malformed[k].find("malformed " + faults[k].first + " bad_input 2 1 0 bad_input: "), std::string::npos)
        << malformed[k];
    EXPECT_NE(malformed[k].find(faults[k].second), std::string::npos) << malformed[k];
  }
}

// No robot configured: the server finds the Cyclone robot by its PointCloud2 publication on a
// topic matching the pattern, and serves it like a configured one.
TEST(Ros2Interop, DiscoveredRobotIsServedLikeAConfiguredOne) {
  InteropRun r;
  run_interop("ros2_discover", {"--ros2-discover", "/fleet/*/points=town"}, "fleet/rover_7", 3, r);
  if (HasFatalFailure()) return;
  ASSERT_EQ(r.rows.size(), 3u);
  expect_poses_like_in_process(r);
  EXPECT_EQ(r.burst_dup, 0);
  EXPECT_NE(r.server_log.find("ROS 2 robot 'fleet/rover_7': PointCloud2 on /fleet/rover_7/points"), std::string::npos)
      << r.server_log;
}

}  // namespace
