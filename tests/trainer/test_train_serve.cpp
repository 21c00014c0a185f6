// The train -> serve flow as an operator runs it, as separate processes on a private DDS domain:
// `reloc_server --model-root M` started first, with the backbone and no scene; `reloc_trainer
// serve` on the same model root; stage 1 and then stage 2 submitted as two jobs with default
// outputs, stage 2 naming stage 1's job; the ModelReady it publishes makes the running server
// serve the new scene, and a training scan localizes near its ground truth.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>

#include "../dds/dds_test_util.hpp"
#include "reloc/client/client.hpp"
#include "reloc/io/dataset.hpp"
#include "reloc/core/geometry.hpp"
#include "reloc/io/sha256.hpp"
#include "reloc/models/bundle.hpp"
#include "synthetic_scene.hpp"

namespace reloc {
namespace {

namespace fs = std::filesystem;
using test::Process;
using namespace std::chrono_literals;

std::string bin(const std::string& rel) { return (fs::path(test::build_dir()) / rel).string(); }

// One `reloc_trainer submit`, bounded by its own --timeout and ours.
struct Submitted {
  int rc;
  std::string log;
};
Submitted submit(const std::string& dom, const fs::path& log, std::vector<std::string> args) {
  std::vector<std::string> a = {bin("trainer/reloc_trainer"),
                                "submit",
                                "--domain",
                                dom,
                                "--dds-profile",
                                "udp",
                                "--no-progress",
                                "--timeout",
                                "150"};
  a.insert(a.end(), args.begin(), args.end());
  Process p(a, log.string());
  const int rc = p.wait(180);
  return {rc, p.log()};
}

TEST(TrainServe, ServerFirstThenStage1AndStage2JobsServeTheNewScene) {
  test::TempDir tmp("train-serve");
  const fs::path data = tmp.path() / "data", models = tmp.path() / "models";
  test::write_synthetic_dataset((data / "town").string(), 31, 3, 12);
  test::write_synthetic_dataset((data / "other").string(), 32, 2, 8);
  fs::create_directories(models);
  // The backbone exists before the server starts (a server never takes one from the network).
  {
    Process bb({bin("trainer/reloc_trainer"), "run", "--stage", "0", "--profile", "tiny", "--epochs", "2",
                "--no-progress", "--dataset", (data / "other").string(), "--out", models.string()},
               tmp.str("stage0.log"));
    ASSERT_EQ(bb.wait(120), 0) << bb.log();
  }
  const int domain = test::test_domain();
  const std::string dom = std::to_string(domain);
  Process server({bin("server/reloc_server"), "--model-root", models.string(), "--domain", dom, "--dds-profile", "udp",
                  "--server-id", "fresh", "--heartbeat", "0.25", "--workers", "1"},
                 tmp.str("server.log"));
  ASSERT_TRUE(server.wait_for_log("ready", 60)) << server.log();
  EXPECT_NE(server.log().find("serving 0 scenes"), std::string::npos) << server.log();
  Process trainer({bin("trainer/reloc_trainer"), "serve", "--domain", dom, "--dds-profile", "udp", "--data-root",
                   data.string(), "--model-root", models.string()},
                  tmp.str("trainer.log"));
  ASSERT_TRUE(trainer.wait_for_log("trainer service on domain", 60)) << trainer.log();

  client::ClientOptions co;
  co.dds.domain = domain;
  co.dds.profile = "udp";
  co.robot_id = "robot_t";
  co.timeout_s = 60;
  client::Client c(co);
  const auto t0 = std::chrono::steady_clock::now();
  while (!c.latest_status() && std::chrono::steady_clock::now() - t0 < 30s) std::this_thread::sleep_for(50ms);
  ASSERT_TRUE(c.latest_status()) << server.log();
  EXPECT_EQ(c.latest_status()->scenes().size(), 0u);  // the heartbeat says it serves nothing yet

  // The profile's 40 stage-1 epochs, 1.5 x its stage-2 epochs (240 steps): about a minute here.
  const std::string tiny = R"({"profile": "tiny", "stage2": {"epochs": 60}})";
  // Stage 2 on its own with a missing stage-1 bundle, or an unknown job: clear errors.
  Submitted r = submit(dom, tmp.path() / "bad1.log",
                       {"--stage", "2", "--dataset", "town", "--scene", "town", "--stage1-bundle",
                        "town/none/town.stage1.safetensors", "--config-json", tiny});
  EXPECT_EQ(r.rc, 1) << r.log;
  EXPECT_NE(r.log.find("stage1_bundle 'town/none/town.stage1.safetensors' does not exist"), std::string::npos) << r.log;
  r = submit(dom, tmp.path() / "bad2.log",
             {"--stage", "2", "--dataset", "town", "--scene", "town", "--from-job", "nope", "--config-json", tiny});
  EXPECT_EQ(r.rc, 1) << r.log;
  EXPECT_NE(r.log.find("stage1_job 'nope' is not a job of this service"), std::string::npos) << r.log;
  // Unchained, stage 2 looks in its own output folder and says how to name the stage-1 bundle.
  r = submit(dom, tmp.path() / "bad3.log",
             {"--stage", "2", "--dataset", "town", "--scene", "town", "--job-id", "lonely", "--config-json", tiny});
  EXPECT_EQ(r.rc, 1) << r.log;
  EXPECT_NE(r.log.find("--from-job"), std::string::npos) << r.log;

  r = submit(dom, tmp.path() / "s1.log",
             {"--stage", "1", "--dataset", "town", "--scene", "town", "--job-id", "s1", "--config-json", tiny});
  ASSERT_EQ(r.rc, 0) << r.log << "\n" << trainer.log();
  const fs::path s1 = models / "town" / "s1" / "town.stage1.safetensors";
  ASSERT_TRUE(fs::exists(s1)) << r.log;
  EXPECT_EQ(models::read_manifest(s1.string()).backbone_sha256,
            sha256_file_hex((models / "backbone.safetensors").string()));
  EXPECT_EQ(c.latest_status()->scenes().size(), 0u);  // stage 1 alone announces nothing

  r = submit(dom, tmp.path() / "s2.log",
             {"--stage", "2", "--dataset", "town", "--scene", "town", "--job-id", "s2", "--from-job", "s1",
              "--config-json", tiny});
  ASSERT_EQ(r.rc, 0) << r.log << "\n" << trainer.log();
  EXPECT_TRUE(fs::exists(models / "town" / "s2" / "town.safetensors")) << r.log;
  EXPECT_NE(trainer.log().find("job s2 builds on job s1"), std::string::npos) << trainer.log();

  // The running server loads the announced bundle; no restart.
  const auto decl = c.wait_for_scene("town", 60);
  ASSERT_TRUE(decl) << server.log();
  EXPECT_EQ(server.log().find("rejected"), std::string::npos) << server.log();
  const Dataset ds = load_dataset((data / "town").string());
  const Sequence& seq = *ds.with_role("train").front();
  int ok = 0, near = 0;
  double best = 1e9;
  std::string errs;
  for (std::size_t i = 0; i < seq.size(); ++i) {
    const client::ClientResult res = c.localize(seq.scan(i), "town").get();
    ASSERT_TRUE(res.replied) << res.status << "\n" << server.log();
    EXPECT_EQ(res.server_id, "fresh");
    if (res.code != msg::STATUS_OK) continue;
    ++ok;
    const double e = translation_error(seq.T_world_lidar[i], res.result.solve.T_world_lidar);
    best = std::min(best, e);
    errs += " " + std::to_string(e).substr(0, 4);
    near += e < 3.0;
  }
  std::printf("%d of %zu training scans ok, %d within 3 m; errors (m):%s\n", ok, seq.size(), near, errs.c_str());
  // An untrained scene model places none within 2 m; this one placed 5 of 12 within 3 m (best 0.7-1.0
  // m) in the runs that set these bounds.
  EXPECT_LT(best, 2.0) << errs;
  EXPECT_GE(near, 3) << "fewer than 3 ok poses within 3 m of the ground truth:" << errs;
  EXPECT_EQ(trainer.stop(), 0) << trainer.log();
  EXPECT_EQ(server.stop(), 0) << server.log();
}

}  // namespace
}  // namespace reloc
