// Faults on a real network path (issue #13): the server runs in one network namespace and the
// robot in another, joined by a veth pair whose both ends drop 10 % of the packets they receive.
// The loss is an nftables rule on each device's ingress hook (numgen random), which sees every IP
// fragment as the link carries it; tc netem would do the same, but this kernel has no sch_netem.
// Mid-stream the link drops everything for 5 s (a partition), then heals back to 10 % loss. Every
// request resolves exactly once (answered ok / low confidence, or timed out to the client), none is
// answered while the link is cut, and replies resume within 2 s of the heal. The DDS profile is the
// shipped `lossy` one (UDP datagrams under the link MTU, fast heartbeats); RELOC_NETEM_PROFILE
// picks another to compare. Needs root (ip netns, nft): without it the binary exits 77 (skipped).
#include <gtest/gtest.h>
#include <fcntl.h>
#include <sched.h>

#include <set>
#include <tuple>

#include "rel_util.hpp"
#include "request_stream.hpp"
#include "reloc/client/client.hpp"

using namespace reloc;
using namespace reloc::test;
using Clock = std::chrono::steady_clock;

namespace {

int sh(const std::string& cmd) { return std::system(("{ " + cmd + "; } > /dev/null 2>&1").c_str()); }

// Two namespaces (server, robot) and a veth pair between them; deleted with the object.
struct LossyLink {
  std::string server_ns, robot_ns, server_if, robot_if;
  bool ok = false;

  LossyLink() {
    const std::string id = std::to_string(::getpid());
    server_ns = "reloc_srv_" + id;
    robot_ns = "reloc_bot_" + id;
    server_if = "rls" + id;
    robot_if = "rlr" + id;
    ok = sh("ip netns add " + server_ns) == 0 && sh("ip netns add " + robot_ns) == 0 &&
         sh("ip link add " + server_if + " netns " + server_ns + " type veth peer name " + robot_if + " netns " +
            robot_ns) == 0;
    for (const auto& [ns, dev, addr] :
         {std::tuple<std::string, std::string, std::string>{server_ns, server_if, "10.77.0.1/24"},
          {robot_ns, robot_if, "10.77.0.2/24"}})
      for (const std::string& cmd :
           {"ip addr add " + addr + " dev " + dev, std::string("ip link set lo up"), "ip link set " + dev + " up",
            // DDS discovery is multicast (239.255.0.1): route it over the link.
            "ip route add 224.0.0.0/4 dev " + dev, std::string("nft add table netdev reloc_fault"),
            "nft add chain netdev reloc_fault in '{ type filter hook ingress device " + dev +
                " priority 0; policy accept; }'"})
        ok = ok && sh("ip netns exec " + ns + " " + cmd) == 0;
    ok = ok && set_loss(10);
  }
  ~LossyLink() {
    sh("ip netns del " + server_ns);
    sh("ip netns del " + robot_ns);
  }
  // Both directions lose this share of their packets.
  bool set_loss(int percent) {
    // numgen yields 0..99; a cut link drops everything.
    const std::string match = percent >= 100 ? "" : "numgen random mod 100 '<' " + std::to_string(percent) + " ";
    const std::string rule =
        "nft flush chain netdev reloc_fault in && nft add rule netdev reloc_fault in " + match + "drop";
    bool changed = true;
    for (const auto& ns : {server_ns, robot_ns})
      changed = changed && sh("ip netns exec " + ns + " sh -c \"" + rule + "\"") == 0;
    return changed;
  }
  // This process (its calling thread, and every thread it starts later) joins the robot's
  // namespace: the DDS participant made afterwards has its sockets there.
  bool enter_robot_ns() const {
    const int fd = ::open(("/var/run/netns/" + robot_ns).c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return false;
    const bool entered = ::setns(fd, CLONE_NEWNET) == 0;
    ::close(fd);
    return entered;
  }
};

}  // namespace

TEST(NetworkFaults, LossAndPartitionEveryRequestResolvesOnceAndServiceResumes) {
  if (::geteuid() != 0 || sh("command -v ip && command -v nft") != 0) GTEST_SKIP() << "needs root, ip and nft";
  const int domain = test_domain();
  const fs::path dir = make_temp_dir("netem");
  const std::string profile = env_or("RELOC_NETEM_PROFILE", "lossy");
  bundles();  // made before the namespaces: reloc_model needs no network
  LossyLink link;
  ASSERT_TRUE(link.ok) << "could not build the namespaces, veth pair and nftables loss rules";

  // The server inside its namespace: `ip netns exec` execs it (same pid, so signals reach it).
  const std::string ip = fs::exists("/usr/sbin/ip") ? "/usr/sbin/ip" : "/sbin/ip";
  std::vector<std::string> args = {ip, "netns", "exec", link.server_ns};
  for (const auto& a : server_args(domain, {"--dds-profile", profile})) args.push_back(a);
  Process srv(args, (dir / "server.log").string());
  ASSERT_TRUE(srv.wait_for_log("ready", 90)) << srv.log();
  ASSERT_TRUE(link.enter_robot_ns());

  client::ClientOptions o;
  o.dds.domain = domain;
  o.dds.profile = profile;
  o.robot_id = "robot_netem";
  o.timeout_s = 4.0;  // above a repaired request's latency, below the partition
  o.retry_interval_s = 1.0;
  o.max_retries = 3;
  o.server_timeout_s = 8.0;  // longer than the partition: the server is not failed over
  client::Client c(o);
  ASSERT_TRUE(c.wait_for_scene("town", 60)) << "no server seen across the lossy link\n" << srv.log();
  RequestStream stream(c, synthetic_scan(4000), "town");
  auto pump = [&](double seconds) { stream.pump(seconds); };
  const auto& done = stream.done;
  pump(8.0);
  // Each side's rule changes in its own `ip netns exec` (tens of ms apart): the link is cut from
  // when both have changed until the first one heals.
  const auto cut_begin = Clock::now();
  ASSERT_TRUE(link.set_loss(100));
  const auto cut_at = Clock::now();
  pump(5.0);
  const auto healed_at = Clock::now();
  ASSERT_TRUE(link.set_loss(10));
  const auto heal_done = Clock::now();
  pump(8.0);
  stream.finish();  // every future resolves

  std::size_t answered_lossy = 0, sent_lossy = 0, timeouts_cut = 0;
  std::optional<double> resume_s;
  std::vector<double> latencies_ms;  // of the requests sent while the link was only lossy
  const auto since_cut = [&](Clock::time_point t) { return std::chrono::duration<double>(t - cut_at).count(); };
  for (const auto& [at, r] : done) {
    EXPECT_TRUE(r.replied || r.status == "timeout") << r.status << ": " << r.message;
    if (r.replied) {
      EXPECT_TRUE(r.code == msg::STATUS_OK || r.code == msg::STATUS_LOW_CONFIDENCE) << r.status << ": " << r.message;
    }
    const auto answered_at = at + std::chrono::microseconds(static_cast<long>(r.latency_ms * 1e3));
    // Nothing crosses a cut link.
    if (r.replied) {
      EXPECT_FALSE(answered_at > cut_at && answered_at < healed_at)
          << "request " << r.request_id << " (sent " << since_cut(at) << " s after the cut) answered "
          << since_cut(answered_at) << " s after the cut, which lasted " << since_cut(healed_at) << " s";
    }
    if (at >= cut_at && at + std::chrono::duration<double>(o.timeout_s) < healed_at) {
      EXPECT_EQ(r.status, "timeout") << "request " << r.request_id << " could not have been answered";
      ++timeouts_cut;
    }
    if (at + std::chrono::duration<double>(o.timeout_s) < cut_begin || at >= heal_done) {
      ++sent_lossy;
      if (r.replied) {
        ++answered_lossy;
        latencies_ms.push_back(r.latency_ms);
      }
    }
    if (r.replied && answered_at >= healed_at) {
      const double s = std::chrono::duration<double>(answered_at - healed_at).count();
      if (!resume_s || s < *resume_s) resume_s = s;
    }
  }
  std::set<uint64_t> ids;
  for (const auto& d : done) EXPECT_TRUE(ids.insert(d.second.request_id).second) << "resolved twice";
  std::sort(latencies_ms.begin(), latencies_ms.end());
  const double p50 = latencies_ms.empty() ? 0 : latencies_ms[latencies_ms.size() / 2];
  const double p95 = latencies_ms.empty() ? 0 : latencies_ms[latencies_ms.size() * 95 / 100];
  std::printf(
      "netem (profile %s): %zu requests; at 10 %% loss %zu of %zu answered; %zu timed out while cut; "
      "latency p50 %.0f ms p95 %.0f ms (sent while lossy); first reply %.2f s after the heal\n",
      profile.c_str(), done.size(), answered_lossy, sent_lossy, timeouts_cut, p50, p95, resume_s.value_or(-1));
  EXPECT_GT(timeouts_cut, 0u);
  // A lossy link slows requests down; it must not stop them.
  EXPECT_GE(answered_lossy * 10, sent_lossy * 8) << "fewer than 80 % answered at 10 % loss";
  ASSERT_TRUE(resume_s.has_value()) << "no reply after the heal\n" << srv.log();
  EXPECT_LT(*resume_s, 2.0);
  EXPECT_EQ(c.foreign_replies(), 0u);
}

// Skipped (no root) exits 77, which ctest's SKIP_RETURN_CODE reports as skipped, not passed.
int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  const int rc = RUN_ALL_TESTS();
  if (rc == 0 && ::testing::UnitTest::GetInstance()->skipped_test_count() > 0) return 77;
  return rc;
}
