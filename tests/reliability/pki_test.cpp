// The PKI scripts/make-pki writes (issue #13): two CAs whose keys stay in DIR/ca, one bundle per
// participant with its own key and nothing else secret, leaf certificates that cannot sign others,
// permissions valid for --days; and revocation: a robot whose certificate was revoked is refused
// by a server restarted with the new CRL, though it kept its old bundle.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <ctime>
#include <set>

#include "rel_util.hpp"
#include "reloc/client/client.hpp"

using namespace reloc;
using namespace reloc::test;

namespace {

int make_pki(const fs::path& out, const std::vector<std::string>& args) {
  const std::string script = (fs::path(env_or("RELOC_SOURCE_DIR", ".")) / "scripts/make-pki").string();
  std::vector<std::string> a = {"/bin/bash", script, "--out", out.string()};
  a.insert(a.end(), args.begin(), args.end());
  Process mk(a, (out.parent_path() / (out.filename().string() + ".log")).string());
  const int rc = mk.wait(60);
  if (rc != 0) ADD_FAILURE() << "make-pki failed:\n" << mk.log();
  return rc;
}

std::string run(const std::string& cmd) {
  std::string out;
  if (FILE* p = ::popen(cmd.c_str(), "r")) {
    std::array<char, 512> buf;
    while (std::fgets(buf.data(), buf.size(), p)) out += buf.data();
    ::pclose(p);
  }
  return out;
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p);
  return {std::istreambuf_iterator<char>(f), {}};
}

reloc::dds::DdsConfig secure(int domain, const fs::path& bundle) {
  reloc::dds::DdsConfig c;
  c.domain = domain;
  c.profile = "udp";
  c.security.dir = bundle.string();  // the participant's own bundle, as a deployment hands it out
  return c;
}

}  // namespace

TEST(Pki, BundlesHoldTheirOwnKeyOnlyAndLeafCertificatesCannotSign) {
  const fs::path out = make_temp_dir("pki_layout") / "fleet";
  ASSERT_EQ(make_pki(out, {"--robots", "robot1,robot2", "--servers", "server", "--trainers", "trainer", "--operators",
                           "operator", "--days", "30"}),
            0);
  const std::set<std::string> bundle_files = {"cert.pem",           "key.pem",        "identity_ca.pem",
                                              "permissions_ca.pem", "governance.p7s", "permissions.xml",
                                              "permissions.p7s",    "crl.pem",        "role"};
  for (const char* name : {"robot1", "robot2", "server", "trainer", "operator"}) {
    std::set<std::string> files;
    for (const auto& e : fs::directory_iterator(out / name)) files.insert(e.path().filename().string());
    EXPECT_EQ(files, bundle_files) << name;
    const fs::path cert = out / name / "cert.pem";
    const std::string ext = run("openssl x509 -in " + cert.string() + " -noout -ext basicConstraints,keyUsage 2>&1");
    EXPECT_NE(ext.find("CA:FALSE"), std::string::npos) << name << ": " << ext;
    EXPECT_EQ(ext.find("Certificate Sign"), std::string::npos) << name << ": " << ext;
    // Signed by the identity CA, which is not the permissions CA.
    EXPECT_NE(
        run("openssl verify -CAfile " + (out / name / "identity_ca.pem").string() + " " + cert.string()).find(": OK"),
        std::string::npos)
        << name;
    EXPECT_EQ(
        run("openssl verify -CAfile " + (out / name / "permissions_ca.pem").string() + " " + cert.string() + " 2>&1")
            .find(": OK"),
        std::string::npos)
        << name << "'s identity verifies against the permissions CA";
    // The permissions end --days (30) after today, not in a fixed year.
    char until[16];
    const std::time_t in30 = std::time(nullptr) + 30 * 86400;
    std::strftime(until, sizeof(until), "%Y-%m-%d", std::gmtime(&in30));
    EXPECT_NE(slurp(out / name / "permissions.xml").find(std::string("<not_after>") + until), std::string::npos)
        << name;
  }
  // The CA keys exist, in the operator's directory only.
  EXPECT_TRUE(fs::is_regular_file(out / "ca" / "identity_ca.key"));
  EXPECT_TRUE(fs::is_regular_file(out / "ca" / "permissions_ca.key"));
  EXPECT_NE(slurp(out / "ca" / "identity_ca.pem"), slurp(out / "ca" / "permissions_ca.pem"));
  // Re-running keeps what exists (same key) and adds the new participant.
  const std::string key_before = slurp(out / "robot1" / "key.pem");
  ASSERT_EQ(make_pki(out, {"--robots", "robot1,robot3", "--servers", "", "--trainers", "", "--operators", ""}), 0);
  EXPECT_EQ(slurp(out / "robot1" / "key.pem"), key_before);
  EXPECT_TRUE(fs::is_regular_file(out / "robot3" / "cert.pem"));
}

TEST(Pki, RevokedRobotIsRefusedAfterTheServerRestartsWithTheNewCrl) {
  const int domain = test_domain();
  const fs::path dir = make_temp_dir("pki_revoke");
  const fs::path out = dir / "fleet";
  ASSERT_EQ(
      make_pki(out, {"--robots", "robot1,robot2", "--servers", "rel_server", "--trainers", "", "--operators", ""}), 0);
  auto server_cmd = [&] {
    return server_args(domain, {"--dds-profile", "udp", "--security-dir", (out / "rel_server").string()});
  };
  auto opts = [&](const fs::path& bundle, const std::string& robot, double timeout) {
    client::ClientOptions o;
    o.dds = secure(domain, bundle);
    o.robot_id = robot;
    o.timeout_s = timeout;
    o.retry_interval_s = 0;
    return o;
  };
  // The robot keeps the bundle it was given before its revocation.
  const fs::path kept = dir / "robot2_kept";
  fs::copy(out / "robot2", kept);
  {
    Process server(server_cmd(), (dir / "server1.log").string());
    ASSERT_TRUE(server.wait_for_log("ready", 90)) << server.log();
    client::Client robot2(opts(kept, "robot2", 60));
    ASSERT_TRUE(robot2.wait_for_scene("town", 30)) << "control: robot2 is served before its revocation\n"
                                                   << server.log();
    EXPECT_TRUE(robot2.localize(synthetic_scan(), "town").get().replied);
  }
  ASSERT_EQ(make_pki(out, {"--revoke", "robot2"}), 0);
  EXPECT_NE(slurp(out / "rel_server" / "crl.pem"), slurp(kept / "crl.pem")) << "the server's bundle has the new CRL";

  Process server(server_cmd(), (dir / "server2.log").string());
  ASSERT_TRUE(server.wait_for_log("ready", 90)) << server.log();
  client::Client robot1(opts(out / "robot1", "robot1", 60));
  ASSERT_TRUE(robot1.wait_for_scene("town", 30)) << server.log();
  client::Client robot2(opts(kept, "robot2", 3));
  EXPECT_TRUE(robot1.localize(synthetic_scan(), "town").get().replied);
  EXPECT_FALSE(robot2.wait_for_scene("town", 3)) << "the revoked robot still discovers the server";
  msg::ScanRequest probe;
  probe.scene("town");
  reloc::dds::fill_scan_points(synthetic_scan(), 0.f, false, probe);
  EXPECT_EQ(robot2.send(probe).get().status, "timeout");
  // Re-issued, robot2 is a fleet member again (with a new certificate).
  ASSERT_EQ(make_pki(out, {"--reissue", "robot2"}), 0);
  EXPECT_NE(slurp(out / "robot2" / "cert.pem"), slurp(kept / "cert.pem"));
  client::Client robot2_new(opts(out / "robot2", "robot2", 60));
  EXPECT_TRUE(robot2_new.wait_for_scene("town", 30)) << server.log();
}
