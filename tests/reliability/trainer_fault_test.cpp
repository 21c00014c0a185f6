// Trainer faults: a job whose output directory cannot be written fails with a clear message while
// the service keeps running; a job SIGKILLed mid-training continues from its last epoch
// checkpoint with --resume and finishes.
#include <gtest/gtest.h>

#include <cstdlib>
#include <sys/stat.h>
#include <unistd.h>

#include "rel_util.hpp"

using namespace reloc;
using namespace reloc::test;

namespace {

// A tiny simulated dataset with three training traversals, made once per test binary run.
const fs::path& data_root() {
  static fs::path root = [] {
    const fs::path d = make_temp_dir("fault_data");
    Process sim({bin("tools/sim/reloc_sim"), "generate", "--preset", "tiny", "--out", (d / "town").string(), "--train",
                 "3", "--test", "0", "--scans", "12", "--no-progress"},
                (d / "sim.log").string());
    if (sim.wait(120) != 0) ADD_FAILURE() << "reloc_sim failed:\n" << sim.log();
    return d;
  }();
  return root;
}

std::vector<std::string> stage1_args(const fs::path& out) {
  return {bin("trainer/reloc_trainer"),
          "run",
          "--stage",
          "1",
          "--profile",
          "tiny",
          "--epochs",
          "150",
          "--threads",
          "1",
          "--seed",
          "5",
          "--no-progress",
          "--dataset",
          (data_root() / "town").string(),
          "--backbone",
          bundles().backbone.string(),
          "--scene",
          "town",
          "--out",
          out.string()};
}

}  // namespace

TEST(TrainerFaults, UnwritableOutputDirFailsTheJobClearly) {
  const fs::path dir = make_temp_dir("fault_unwritable");
  const fs::path models = dir / "models";
  fs::create_directories(models / "locked");
  fs::copy_file(bundles().backbone, models / "backbone.safetensors");
  ::chmod((models / "locked").c_str(), 0555);
  const int domain = test_domain();
  // A copy of the DDS profiles nobody can read: the checkout may sit in a 0700 directory.
  const char* src = std::getenv("RELOC_SOURCE_DIR");
  ASSERT_NE(src, nullptr);
  fs::copy_file(fs::path(src) / "dds/profiles/reloc_profiles.xml", dir / "reloc_profiles.xml");
  ::chmod(dir.c_str(), 0755);
  const std::vector<std::string> dds = {"--domain", std::to_string(domain), "--dds-profile",
                                        "udp",      "--dds-profiles-file",  (dir / "reloc_profiles.xml").string()};
  // Root writes anywhere: run the service as nobody so the mode bits apply.
  std::vector<std::string> serve;
  if (::geteuid() == 0) {
    ASSERT_EQ(::chown(models.c_str(), 65534, 65534), 0);  // its model root, but not locked/
    serve = {"/usr/bin/setpriv", "--reuid=65534", "--regid=65534", "--clear-groups", "--"};
  }
  for (const std::string& a : {bin("trainer/reloc_trainer"), std::string("serve"), std::string("--data-root"),
                               data_root().string(), std::string("--model-root"), models.string()})
    serve.push_back(a);
  serve.insert(serve.end(), dds.begin(), dds.end());
  Process service(serve, (dir / "serve.log").string());
  ASSERT_TRUE(service.wait_for_log("ready", 60)) << service.log();

  auto submit = [&](const std::string& out, const fs::path& log) {
    std::vector<std::string> a = {bin("trainer/reloc_trainer"),
                                  "submit",
                                  "--no-progress",
                                  "--timeout",
                                  "120",
                                  "--stage",
                                  "1",
                                  "--dataset",
                                  "town",
                                  "--scene",
                                  "town",
                                  "--out",
                                  out,
                                  "--config-json",
                                  R"({"profile": "tiny", "stage1": {"epochs": 2}})"};
    a.insert(a.end(), dds.begin(), dds.end());
    Process p(a, log.string());
    const int rc = p.wait(150);
    return std::make_pair(rc, p.log());
  };
  auto [rc, out] = submit("locked/town", dir / "submit1.log");
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("failed"), std::string::npos) << out;
  EXPECT_NE(out.find("cannot create output directory"), std::string::npos) << out;
  EXPECT_NE(out.find("locked/town"), std::string::npos) << out;
  EXPECT_NE(out.find("ermission denied"), std::string::npos) << out;
  // The service survived the bad job and still runs good ones.
  auto [rc2, out2] = submit("town/ok", dir / "submit2.log");
  EXPECT_EQ(rc2, 0) << out2 << "\n" << service.log();
  EXPECT_TRUE(fs::exists(models / "town/ok/town.stage1.safetensors")) << out2;
  service.signal(SIGTERM);
  EXPECT_EQ(service.wait(30), 0) << service.log();
}

TEST(TrainerFaults, KilledJobResumesFromItsCheckpoint) {
  const fs::path dir = make_temp_dir("fault_resume");
  const fs::path out = dir / "job";
  const fs::path ckpt = out / "checkpoints" / "stage1.pt";
  {
    Process job(stage1_args(out), (dir / "killed.log").string());
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(90);
    while (!fs::exists(ckpt) && std::chrono::steady_clock::now() < end)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    ASSERT_TRUE(fs::exists(ckpt)) << "no checkpoint after 90 s\n" << job.log();
    std::this_thread::sleep_for(std::chrono::milliseconds(500));  // a few epochs further
    job.signal(SIGKILL);
    ASSERT_EQ(job.wait(10), 128 + SIGKILL) << "the job ended before it was killed\n" << job.log();
  }
  EXPECT_FALSE(fs::exists(out / "job.json"));
  std::vector<std::string> again = stage1_args(out);
  again.push_back("--resume");
  Process resumed(again, (dir / "resumed.log").string());
  ASSERT_EQ(resumed.wait(180), 0) << resumed.log();
  const std::string log = resumed.log();
  const auto at = log.find("resuming after epoch ");
  ASSERT_NE(at, std::string::npos) << log;
  EXPECT_GT(std::stoi(log.substr(at + 21)), 0) << log;
  EXPECT_TRUE(fs::exists(out / "job.json"));
  EXPECT_TRUE(fs::exists(out / "town.stage1.safetensors")) << log;
}
