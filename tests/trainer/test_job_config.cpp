// Job config: profile defaults, strict parsing, overrides; k-means and positive groups.
#include <gtest/gtest.h>

#include "reloc/trainer/job_config.hpp"

namespace reloc::trainer {
namespace {

using nlohmann::json;

TEST(JobConfig, PaperDefaultsAndRoundTrip) {
  const JobConfig c = JobConfig::defaults("paper");
  EXPECT_EQ(c.stage1.epochs, 50);
  EXPECT_EQ(c.stage1.batch, 512);
  EXPECT_EQ(c.stage2.epochs, 25);
  // torch OneCycleLR(max_lr=5e-3) defaults: 5e-3/25 -> 5e-3 -> 2e-4/1e4.
  EXPECT_DOUBLE_EQ(c.stage2.lr_min, 2e-4);
  EXPECT_DOUBLE_EQ(c.stage2.lr_max, 5e-3);
  EXPECT_DOUBLE_EQ(c.stage2.final_div, 1e4);
  EXPECT_DOUBLE_EQ(c.stage2.grad_clip, 1.0);
  EXPECT_GT(c.stage1_aug_variants, 0);  // stage 1 augmented as in the reference
  EXPECT_EQ(c.samples_per_scan, 256);
  EXPECT_EQ(c.lfe_context_cells, 0);  // the reference attends over every cell of a scan
  EXPECT_EQ(c.regressor_width, 0);  // the profile's (paper: the input width, as the reference)
  EXPECT_DOUBLE_EQ(c.pose_beta, 100.0);
  EXPECT_DOUBLE_EQ(c.barlow_weight, 1e-4);
  EXPECT_DOUBLE_EQ(c.barlow_lambda, 5e-3);
  EXPECT_DOUBLE_EQ(c.augment.yaw_deg, 10.0);
  const JobConfig back = JobConfig::from_json(c.to_json());
  EXPECT_EQ(back.to_json(), c.to_json());
}

TEST(JobConfig, GlobalNoiseDefaultsRoundTripAndIsChecked) {
  // cpu: the reference's 0.1 (ablation row 9); paper: < 0, the profile's own value.
  EXPECT_DOUBLE_EQ(JobConfig::defaults("cpu").global_noise, 0.1);
  EXPECT_EQ(JobConfig::defaults("cpu").lfe_context_cells, 512);  // ablation row 17
  EXPECT_LT(JobConfig::defaults("paper").global_noise, 0.0);
  JobConfig c = JobConfig::defaults("cpu");
  c.global_noise = 0.05;
  EXPECT_DOUBLE_EQ(JobConfig::from_json(c.to_json()).global_noise, 0.05);
  EXPECT_EQ(c.validate(), "");
  c.global_noise = 11;
  EXPECT_NE(c.validate().find("global_noise"), std::string::npos);
  EXPECT_THROW(JobConfig::from_json(json{{"global_noise", "loud"}}), std::invalid_argument);
}

TEST(JobConfig, NewFieldsRoundTripAndAreChecked) {
  JobConfig c = JobConfig::defaults("cpu");
  c.stage2.final_div = 30;
  c.stage1_aug_variants = 5;
  c.probe_dataset = "data/probe";
  const JobConfig back = JobConfig::from_json(c.to_json());
  EXPECT_DOUBLE_EQ(back.stage2.final_div, 30);
  EXPECT_EQ(back.stage1_aug_variants, 5);
  EXPECT_EQ(back.probe_dataset, "data/probe");
  EXPECT_THROW(JobConfig::from_json(json{{"stage2", {{"final_div", 0.5}}}}), std::invalid_argument);
  EXPECT_THROW(JobConfig::from_json(json{{"stage1_aug_variants", 65}}), std::invalid_argument);
}

TEST(JobConfig, Stage1BundleRoundTripsAndIsForStage2Only) {
  JobConfig c = JobConfig::defaults("tiny");
  c.stage = Stage::k2;
  c.stage1_bundle = "models/town/s1/town.stage1.safetensors";
  EXPECT_EQ(JobConfig::from_json(c.to_json()).stage1_bundle, c.stage1_bundle);
  EXPECT_EQ(JobConfig::defaults("tiny").stage1_bundle, "");  // default: OUT/<scene>.stage1.safetensors
  for (const char* stage : {"0", "1", "all"}) {
    try {
      JobConfig::from_json(json{{"stage", stage}, {"stage1_bundle", "x.safetensors"}});
      ADD_FAILURE() << "stage " << stage << " accepted stage1_bundle";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("stage1_bundle names what a stage-2 job builds on"), std::string::npos)
          << e.what();
    }
  }
  EXPECT_THROW(JobConfig::from_json(json{{"stage", "2"}, {"stage1_bundle", 3}}), std::invalid_argument);
}

TEST(JobConfig, RejectsUnknownKeysAndBadValues) {
  EXPECT_THROW(JobConfig::from_json(json{{"epochs", 3}}), std::invalid_argument);
  EXPECT_THROW(JobConfig::from_json(json{{"stage2", {{"epoch", 3}}}}), std::invalid_argument);
  EXPECT_THROW(JobConfig::from_json(json{{"augment", {{"p_roll", 0.5}}}}), std::invalid_argument);
  EXPECT_THROW(JobConfig::from_json(json{{"stage1", {{"epochs", "many"}}}}), std::invalid_argument);
  EXPECT_THROW(JobConfig::from_json(json{{"stage", "3"}}), std::invalid_argument);
  EXPECT_THROW(JobConfig::from_json(json{{"augment", {{"p_yaw", 1.5}}}}), std::invalid_argument);
  try {
    JobConfig::from_json(json{{"stage2", {{"epoch", 3}}}}, "job.json");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("unknown key 'epoch'"), std::string::npos) << e.what();
  }
}

TEST(JobConfig, TheFieldTableIsTheOneDefinition) {
  // Every key to_json writes is one the parser knows, and every profile's config reads back whole.
  for (const char* profile : {"tiny", "cpu", "paper"}) {
    JobConfig c = JobConfig::defaults(profile);
    c.stage = Stage::k1;
    c.global_head = GlobalHead::kLightloc;
    c.device = Device::kCuda;
    c.scene_geometry = SceneGeometryMode::kAuto;
    c.seed = 12345678901ull;
    c.stage2.batch = 3;
    c.augment.shift_m = 0.25;
    const json j = c.to_json();
    EXPECT_EQ(j.at("stage"), "1");
    EXPECT_EQ(j.at("global_head"), "lightloc");
    EXPECT_EQ(j.at("device"), "cuda");
    EXPECT_EQ(j.at("scene_geometry"), "auto");
    const JobConfig back = JobConfig::from_json(j);
    EXPECT_EQ(back.to_json(), j) << profile;
    EXPECT_EQ(back.seed, 12345678901ull);
    EXPECT_EQ(back.stage2.batch, 3);
  }
}

TEST(JobConfig, RangesAndChoicesNameTheFieldAndWhatIsAllowed) {
  const auto problem = [](const json& j) {
    try {
      JobConfig::from_json(j, "job.json");
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(problem(json{{"threads", 2000}}), "job.json: threads must be in [0, 1024]");
  EXPECT_EQ(problem(json{{"stage2", {{"warmup", 1.0}}}}), "job.json: stage2.warmup must be in [0, 1)");
  EXPECT_EQ(problem(json{{"stage1", {{"lr_min", 0.0}}}}), "job.json: stage1.lr_min must be in (0, 10]");
  EXPECT_EQ(problem(json{{"augment", {{"shift_m", -1.0}}}}), "job.json: augment.shift_m must be >= 0");
  EXPECT_EQ(problem(json{{"voxel_size", 0.0}}), "job.json: voxel_size must be in (0, 10]");
  EXPECT_EQ(problem(json{{"device", "gpu"}}), "job.json: device must be cpu or cuda (got 'gpu')");
  EXPECT_EQ(problem(json{{"stage", 2}}), "job.json: stage must be 0, 1, 2 or all (got '2')");
  EXPECT_EQ(problem(json{{"stage1", {{"lr_min", 1e-2}, {"lr_max", 1e-3}}}}),
            "job.json: stage1: need 0 < lr_min <= lr_max");
  EXPECT_NE(problem(json{{"augment", {{"p_roll", 0.5}}}}).find("unknown key 'p_roll' (known: p_yaw, yaw_deg"),
            std::string::npos);
  EXPECT_EQ(problem(json{{"stage", "2"}, {"device", "cpu"}}), "accepted");
}

TEST(JobConfig, OverridesMergeOverProfileDefaults) {
  json ov = json::object();
  apply_override(ov, "stage2.epochs=3");
  apply_override(ov, "global_head=lightloc");
  apply_override(ov, "augment.shift_m=0.5");
  apply_override(ov, "profile=tiny");
  const JobConfig c = resolve_config("cpu", "", ov);
  EXPECT_EQ(c.profile, "tiny");
  EXPECT_EQ(c.stage2.epochs, 3);
  EXPECT_EQ(c.stage2.batch, JobConfig::defaults("tiny").stage2.batch);  // the rest kept
  EXPECT_EQ(c.global_head, GlobalHead::kLightloc);
  EXPECT_DOUBLE_EQ(c.augment.shift_m, 0.5);
  EXPECT_THROW(apply_override(ov, "novalue"), std::invalid_argument);
  EXPECT_THROW(apply_override(ov, "=3"), std::invalid_argument);
}

}  // namespace
}  // namespace reloc::trainer
