// The reloc_trainer executable: a job SIGKILLed mid-epoch resumes with --resume to the same result
// as an uninterrupted run; bad jobs fail with a clear message and a non-zero exit.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "reloc/io/config.hpp"
#include "reloc/trainer/job_config.hpp"
#include "synthetic_scene.hpp"
#include "trainer_cmd.hpp"

namespace reloc {
namespace {

namespace fs = std::filesystem;

using test::CmdResult;
using test::trainer_bin;
CmdResult run(const std::string& args) { return test::run_trainer(args); }

class TrainerCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tmp_ = new test::TempDir("trainer-cli");
    test::write_synthetic_dataset(tmp_->str("data"), 21, 3, 16);
    // A quickly pre-trained backbone for the stage-1 jobs below.
    const CmdResult r = run("run --stage 0 --profile tiny --epochs 1 --no-progress --dataset " + tmp_->str("data") +
                            " --out " + tmp_->str("bb"));
    ASSERT_EQ(r.rc, 0) << r.output;
  }
  static void TearDownTestSuite() { delete tmp_; }
  static std::string stage1_args(const std::string& out) {
    return "run --stage 1 --profile tiny --epochs 25 --threads 1 --seed 5 --no-progress --dataset " +
           tmp_->str("data") + " --backbone " + tmp_->str("bb/backbone.safetensors") + " --out " + out;
  }
  static test::TempDir* tmp_;
};
test::TempDir* TrainerCli::tmp_ = nullptr;

TEST_F(TrainerCli, KilledJobResumesToTheSameResult) {
  const std::string ref = tmp_->str("ref"), killed = tmp_->str("killed");
  const CmdResult a = run(stage1_args(ref));
  ASSERT_EQ(a.rc, 0) << a.output;

  const std::string cmd = trainer_bin() + " " + stage1_args(killed) + " > " + tmp_->str("killed.log") + " 2>&1";
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    setpgid(0, 0);
    execl("/bin/sh", "sh", "-c", ("exec " + cmd).c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  const std::string ckpt = killed + "/checkpoints/stage1.pt";
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(90);
  while (!fs::exists(ckpt) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_TRUE(fs::exists(ckpt)) << "no checkpoint after 90 s";
  std::this_thread::sleep_for(std::chrono::milliseconds(150));  // into the next epoch
  kill(pid, SIGKILL);
  int st = 0;
  waitpid(pid, &st, 0);
  ASSERT_TRUE(WIFSIGNALED(st)) << "the job finished before it could be killed";
  EXPECT_FALSE(fs::exists(killed + "/job.json"));
  EXPECT_FALSE(fs::exists(ckpt + ".tmp") && !fs::exists(ckpt));

  const CmdResult b = run(stage1_args(killed) + " --resume");
  ASSERT_EQ(b.rc, 0) << b.output;
  EXPECT_NE(b.output.find("resuming after epoch"), std::string::npos) << b.output;
  const auto ja = load_json_file(ref + "/job.json"), jb = load_json_file(killed + "/job.json");
  const double la = ja["stages"]["stage1"]["losses"]["loss"], lb = jb["stages"]["stage1"]["losses"]["loss"];
  EXPECT_NEAR(la, lb, 1e-4 * std::max(1.0, std::abs(la))) << "resumed run diverged from the uninterrupted one";
  // One CSV row per step of every epoch, the interrupted epoch not duplicated.
  auto rows = [](const std::string& f) {
    std::ifstream in(f);
    std::string line;
    int n = -1;
    while (std::getline(in, line)) ++n;
    return n;
  };
  EXPECT_EQ(rows(ref + "/stage1_log.csv"), rows(killed + "/stage1_log.csv"));
}

TEST_F(TrainerCli, BadJobsFailWithClearMessages) {
  const std::string out = tmp_->str("bad");
  CmdResult r = run("run --stage 1 --profile tiny --no-progress --dataset /nonexistent/ds --out " + out);
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.output.find("'/nonexistent/ds' does not exist"), std::string::npos) << r.output;

  fs::create_directories(out);
  const std::string cfg = out + "/cfg.json";
  write_file_atomic(cfg, R"({"stage1": {"epochs": 2, "epochz": 3}})");
  r = run(stage1_args(out) + " --config " + cfg);
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.output.find("unknown key 'epochz'"), std::string::npos) << r.output;

  write_file_atomic(cfg, R"({"learning_rate": 0.1})");
  r = run(stage1_args(out) + " --config " + cfg);
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.output.find("unknown key 'learning_rate'"), std::string::npos) << r.output;

  write_file_atomic(cfg, R"({"stage1": {"epochs": 2,}})");
  r = run(stage1_args(out) + " --config " + cfg);
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.output.find("cfg.json"), std::string::npos) << r.output;

  r = run(stage1_args(out) + " --set stage1.lr_min=0.1 --set stage1.lr_max=0.01");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.output.find("lr_min <= lr_max"), std::string::npos) << r.output;

  r = run(stage1_args(out) + " --set global_head=netvlad");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.output.find("global_head must be reloc or lightloc"), std::string::npos) << r.output;

  // Stage 2 without its stage-1 bundle.
  r = run("run --stage 2 --profile tiny --no-progress --dataset " + tmp_->str("data") + " --backbone " +
          tmp_->str("bb/backbone.safetensors") + " --out " + out);
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.output.find("run --stage 1 first"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--stage1-bundle PATH"), std::string::npos) << r.output;
  // ... or naming one that is not there, or that is not a stage-1 bundle (here: the backbone).
  const std::string stage2 = "run --stage 2 --profile tiny --no-progress --dataset " + tmp_->str("data") +
                             " --backbone " + tmp_->str("bb/backbone.safetensors") + " --out " + out;
  r = run(stage2 + " --stage1-bundle " + tmp_->str("nowhere.stage1.safetensors"));
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.output.find("nowhere.stage1.safetensors': stage1_bundle does not exist"), std::string::npos) << r.output;
  r = run(stage2 + " --stage1-bundle " + tmp_->str("bb/backbone.safetensors"));
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.output.find("is not a stage-1 bundle (kind 'backbone'"), std::string::npos) << r.output;
  // Only stage 2 builds on one.
  r = run(stage1_args(out) + " --stage1-bundle " + tmp_->str("bb/backbone.safetensors"));
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.output.find("stage1_bundle names what a stage-2 job builds on"), std::string::npos) << r.output;

  // A backbone of another profile.
  r = run("run --stage 1 --profile cpu --no-progress --dataset " + tmp_->str("data") + " --backbone " +
          tmp_->str("bb/backbone.safetensors") + " --out " + out);
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.output.find("trained for profile 'tiny'"), std::string::npos) << r.output;
}

TEST_F(TrainerCli, PrintConfigShowsOverrides) {
  const CmdResult r = run(
      "run --stage 2 --profile tiny --epochs 7 --set augment.p_yaw=0.25 --no-lfe --print-config --dataset x --out y");
  ASSERT_EQ(r.rc, 0) << r.output;
  const auto j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j["stage2"]["epochs"], 7);
  EXPECT_EQ(j["stage1"]["epochs"], trainer::JobConfig::defaults("tiny").stage1.epochs);
  EXPECT_DOUBLE_EQ(j["augment"]["p_yaw"].get<double>(), 0.25);
  EXPECT_FALSE(j["lfe"].get<bool>());
}

TEST_F(TrainerCli, EveryFlagComesFromTheFieldTableAndIsCheckedLikeAConfigFile) {
  CmdResult r =
      run("run --stage 1 --profile tiny --global lightloc --device cuda --threads 3 --seed 9 --clusters 5 "
          "--aug-variants 0 --scan-step 2 --max-scans 7 --resume --no-progress --scene s --backbone b "
          "--dataset x --dataset z --backbone-dataset w --print-config --out y");
  ASSERT_EQ(r.rc, 0) << r.output;
  const auto j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j["stage"], "1");
  EXPECT_EQ(j["global_head"], "lightloc");
  EXPECT_EQ(j["device"], "cuda");
  EXPECT_EQ(j["threads"], 3);
  EXPECT_EQ(j["seed"], 9);
  EXPECT_EQ(j["clusters"], 5);
  EXPECT_EQ(j["aug_variants"], 0);
  EXPECT_EQ(j["scan_step"], 2);
  EXPECT_EQ(j["max_scans"], 7);
  EXPECT_TRUE(j["resume"].get<bool>());
  EXPECT_FALSE(j["progress"].get<bool>());
  EXPECT_EQ(j["datasets"], nlohmann::json::array({"x", "z"}));
  EXPECT_EQ(j["backbone_datasets"], nlohmann::json::array({"w"}));
  EXPECT_EQ(j["out"], "y");
  // A flag's value is range-checked by the same table as a config file's.
  r = run("run --stage 1 --threads 5000 --dataset x --out y --print-config");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.output.find("threads must be in [0, 1024]"), std::string::npos) << r.output;
  // A closed choice is refused by the parser, before any config is read.
  r = run("run --stage 1 --device tpu --dataset x --out y --print-config");
  EXPECT_NE(r.rc, 0);
  EXPECT_NE(r.output.find("tpu"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace reloc
