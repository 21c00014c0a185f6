// The multi-robot path of docker/compose.yaml without containers: the same processes with the
// same arguments (reloc_server on the /models layout, reloc_trainer serve, two robots replaying
// different traversals) on one private domain over the UDP-only profile compose uses, plus the
// health check the server container runs; secured as compose secures them: the PKI of its `pki`
// service, each process given only its own bundle.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "deploy_util.hpp"
#include "reloc/io/results_csv.hpp"

namespace {

using namespace reloc::deploy_test;

std::string src(const std::string& rel) {
  return (fs::path(reloc::test::env_or("RELOC_SOURCE_DIR", ".")) / rel).string();
}

TEST(Fleet, ServerTrainerAndTwoRobotsOnOneDomain) {
  const World& w = world();
  ASSERT_GE(w.sequences.size(), 2u);
  const int domain = reloc::test::test_domain();
  const std::string dom = std::to_string(domain);
  const fs::path dir = reloc::test::make_temp_dir("fleet");
  // compose sets these for every service.
  setenv("RELOC_DDS_PROFILE", "udp", 1);
  setenv("RELOC_DOMAIN", dom.c_str(), 1);
  // compose's pki service, and each participant's bundle where RELOC_SECURITY_DIR points.
  const fs::path pki = dir / "pki";
  {
    Process mk({"/bin/bash", src("scripts/make-pki"), "--out", pki.string(), "--robots", "robot-1,robot-2", "--servers",
                "server-1", "--trainers", "trainer", "--operators", "monitor", "--days", "365"},
               (dir / "pki.log").string());
    ASSERT_EQ(mk.wait(60), 0) << mk.log();
  }
  auto bundle = [&](const std::string& who) { setenv("RELOC_SECURITY_DIR", (pki / who).c_str(), 1); };

  bundle("server-1");
  auto server = start_server(domain, "server-1", dir / "server.log");
  EXPECT_NE(server->log().find("DDS Security on"), std::string::npos) << server->log();
  fs::create_directories(dir / "trainer_models");
  bundle("trainer");
  Process trainer({bin("trainer/reloc_trainer"), "serve", "--data-root", (w.dir / "data").string(), "--model-root",
                   (dir / "trainer_models").string(), "--domain", dom},
                  (dir / "trainer.log").string());
  ASSERT_TRUE(trainer.wait_for_log("trainer service on domain", 60)) << trainer.log();
  setenv("RELOC_HEALTH_SECURITY_DIR", (pki / "monitor").c_str(), 1);  // as in the server container

  // The server container's health check: healthy while server-1's heartbeat advances ...
  setenv("RELOC_CLIENT", bin("client/reloc_client").c_str(), 1);
  setenv("RELOC_SERVER_ID", "server-1", 1);
  {
    Process health({src("scripts/healthcheck")}, (dir / "health.log").string());
    EXPECT_EQ(health.wait(30), 0) << health.log();
  }
  // ... and unhealthy, within its timeout, for a server that is not there.
  setenv("RELOC_SERVER_ID", "server-9", 1);
  setenv("RELOC_HEALTH_TIMEOUT", "5", 1);  // long enough to hear server-1 on a loaded machine
  {
    Process health({src("scripts/healthcheck")}, (dir / "health_bad.log").string());
    EXPECT_EQ(health.wait(30), 1) << health.log();
    EXPECT_NE(health.log().find("heard: server-1"), std::string::npos) << health.log();
  }
  unsetenv("RELOC_SERVER_ID");
  unsetenv("RELOC_HEALTH_TIMEOUT");

  std::vector<std::unique_ptr<Process>> robots;
  for (std::size_t r = 0; r < 2; ++r) {
    const std::string id = "robot-" + std::to_string(r + 1);
    bundle(id);
    robots.push_back(std::make_unique<Process>(std::vector<std::string>{bin("client/reloc_client"),
                                                                        "replay",
                                                                        w.data.string(),
                                                                        "--scene",
                                                                        "town",
                                                                        "--sequence",
                                                                        w.sequences[r],
                                                                        "--robot-id",
                                                                        id,
                                                                        "--rate",
                                                                        "5",
                                                                        "--domain",
                                                                        dom,
                                                                        "--wait-server",
                                                                        "60",
                                                                        "--timeout",
                                                                        "60",
                                                                        "--no-progress",
                                                                        "--out",
                                                                        (dir / (id + ".csv")).string()},
                                               (dir / (id + ".log")).string()));
  }
  for (std::size_t r = 0; r < robots.size(); ++r) {
    ASSERT_EQ(robots[r]->wait(240), 0) << robots[r]->log();
    const nlohmann::json s = summary_of(robots[r]->log());
    ASSERT_FALSE(s.is_null()) << robots[r]->log();
    EXPECT_EQ(s["requests"].get<std::size_t>(), w.scans[r]);
    int answered = 0;
    for (const auto& [status, count] : s["statuses"].items()) {
      EXPECT_TRUE(status == "ok" || status == "low_confidence") << status << " x" << count;
      answered += count.get<int>();
    }
    EXPECT_EQ(answered, static_cast<int>(w.scans[r]));
    EXPECT_EQ(s["servers"]["server-1"].get<int>(), static_cast<int>(w.scans[r]));
    EXPECT_EQ(s["foreign_replies"].get<int>(), 0);
    // One CSV row per scan, for reloc_eval.
    EXPECT_EQ(reloc::read_results_csv((dir / ("robot-" + std::to_string(r + 1) + ".csv")).string()).size(), w.scans[r]);
    std::printf("%s: %s\n", ("robot-" + std::to_string(r + 1)).c_str(), s.dump().c_str());
  }
  // The trainer service ran alongside the whole time and stops cleanly, like the server.
  EXPECT_EQ(trainer.stop(), 0) << trainer.log();
  EXPECT_EQ(server->stop(), 0) << server->log();
  unsetenv("RELOC_CLIENT");
  unsetenv("RELOC_SECURITY_DIR");
  unsetenv("RELOC_HEALTH_SECURITY_DIR");
}

}  // namespace

namespace {

// docker/reloc_discovery_profiles.xml works with Fast DDS 2.9: participants using it find each
// other only through a running discovery server (no multicast fallback), as on a network without
// multicast. Same file, with the address of a discovery server started here on loopback.
// (It failed until our participants stopped sending TypeObjects: the 2.9.1 discovery server
// segfaulted on them; dds/src/participant.cpp.)
TEST(Fleet, DiscoveryServerProfilesConnectOnlyThroughTheServer) {
  const World& w = world();
  (void)w;
  const int domain = reloc::test::test_domain(2);
  const fs::path dir = reloc::test::make_temp_dir("discovery");
  unsetenv("RELOC_SECURITY_DIR");  // the discovery server takes no DDS Security settings (compose.yaml)
  const int port = 21000 + static_cast<int>(::getpid() % 4000);
  std::ifstream in(src("docker/reloc_discovery_profiles.xml"));
  std::stringstream ss;
  ss << in.rdbuf();
  std::string xml = ss.str();
  for (auto [from, to] :
       {std::pair<std::string, std::string>{"<address>172.28.0.2</address>", "<address>127.0.0.1</address>"},
        {"<port>11811</port>", "<port>" + std::to_string(port) + "</port>"}}) {
    std::size_t n = 0;
    for (auto at = xml.find(from); at != std::string::npos; at = xml.find(from, at)) {
      xml.replace(at, from.size(), to);
      ++n;
    }
    ASSERT_EQ(n, 3u) << from;  // the shm, udp and lossy participant profiles
  }
  const fs::path profiles = dir / "discovery_profiles.xml";
  std::ofstream(profiles) << xml;
  setenv("RELOC_DDS_PROFILES_FILE", profiles.c_str(), 1);
  setenv("RELOC_DDS_PROFILE", "udp", 1);

  auto server = start_server(domain, "server-d", dir / "server.log");
  auto status = [&](const std::string& log, double timeout) {
    Process p({bin("client/reloc_client"), "status", "--server-id", "server-d", "--domain", std::to_string(domain),
               "--timeout", std::to_string(timeout)},
              (dir / log).string());
    return p.wait(timeout + 30);
  };
  EXPECT_EQ(status("before.log", 3), 1) << "found the server without the discovery server";
  Process discovery({"/usr/bin/fast-discovery-server", "-i", "0", "-l", "127.0.0.1", "-p", std::to_string(port)},
                    (dir / "discovery.log").string());
  EXPECT_EQ(status("after.log", 20), 0) << "not found through the discovery server";
  unsetenv("RELOC_DDS_PROFILES_FILE");
  EXPECT_EQ(server->stop(), 0) << server->log();
}

}  // namespace
