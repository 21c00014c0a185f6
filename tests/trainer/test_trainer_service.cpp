// A real `reloc_trainer serve` process on its own DDS domain: a good job submitted with
// `reloc_trainer submit` runs through to done (and a ModelReady is published), bad jobs (missing
// dataset, a path escaping the data root, an invalid config) fail with a clear message while the
// service keeps running and takes the next job.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "synthetic_scene.hpp"
#include "trainer_cmd.hpp"

namespace reloc {
namespace {

namespace fs = std::filesystem;

using test::CmdResult;
using test::trainer_bin;
CmdResult run(const std::string& args) { return test::run_trainer(args); }

std::string slurp(const std::string& f) {
  std::ifstream in(f);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(TrainerService, JobsThroughDdsToDoneAndFailed) {
  test::TempDir tmp("trainer-svc");
  const std::string data = tmp.str("data"), models = tmp.str("models");
  test::write_synthetic_dataset(data + "/town", 31, 3, 12);
  test::write_synthetic_dataset(data + "/other", 32, 2, 8);
  fs::create_directories(models);
  const CmdResult bb =
      run("run --stage 0 --profile tiny --epochs 1 --no-progress --dataset " + data + "/other --out " + models);
  ASSERT_EQ(bb.rc, 0) << bb.output;

  int domain_lock = -1;  // held for the test: no other suite's server on this domain
  const int domain = test::claim_dds_domain(100, 100, static_cast<std::size_t>(getpid()), domain_lock);
  const std::string dom = " --domain " + std::to_string(domain) + " --dds-profile udp";
  const std::string log = tmp.str("serve.log");
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const std::string cmd = "exec " + trainer_bin() + " serve" + dom + " --data-root " + data + " --model-root " +
                            models + " > " + log + " 2>&1";
    execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  const std::string tiny = R"('{"profile": "tiny", "stage1": {"epochs": 3}, "stage2": {"epochs": 3}}')";

  CmdResult r =
      run("submit" + dom + " --no-progress --timeout 120 --stage 1 --dataset missing --scene x --config-json " + tiny);
  EXPECT_EQ(r.rc, 1) << r.output;
  EXPECT_NE(r.output.find("failed"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("does not exist"), std::string::npos) << r.output;

  r = run("submit" + dom + " --no-progress --timeout 60 --stage 1 --dataset ../etc --scene x --config-json " + tiny);
  EXPECT_EQ(r.rc, 1) << r.output;
  EXPECT_NE(r.output.find("escapes"), std::string::npos) << r.output;

  r = run("submit" + dom + " --no-progress --timeout 60 --stage 1 --dataset town --scene x --config-json " +
          R"('{"profile": "tiny", "stage1": {"epochz": 3}}')");
  EXPECT_EQ(r.rc, 1) << r.output;
  EXPECT_NE(r.output.find("unknown key 'epochz'"), std::string::npos) << r.output;

  ASSERT_EQ(kill(pid, 0), 0) << "the service died on a bad job:\n" << slurp(log);
  r = run("submit" + dom + " --no-progress --timeout 240 --stage all --dataset town --scene town --job-id good1 " +
          "--config-json " + tiny);
  EXPECT_EQ(r.rc, 0) << r.output << "\n" << slurp(log);
  EXPECT_NE(r.output.find("running"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("done"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(models + "/town/good1/town.safetensors")) << r.output;

  kill(pid, SIGTERM);
  int st = 0;
  waitpid(pid, &st, 0);
  EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << slurp(log);
  const std::string l = slurp(log);
  EXPECT_NE(l.find("model ready: scene town"), std::string::npos) << l;
}

}  // namespace
}  // namespace reloc
