// Trains the tiny profile's stages 0, 1, 2 on a tiny dataset and checks that it learned: stage-1
// pose error and stage-2 coordinate error on the training data fall well below their value at
// initialisation, and the exported bundle localizes training scans in the Localizer.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "reloc/io/dataset.hpp"
#include "reloc/core/geometry.hpp"
#include "reloc/models/bundle.hpp"
#include "reloc/models/localizer.hpp"
#include "reloc/trainer/job.hpp"
#include "synthetic_scene.hpp"

namespace reloc {
namespace {

// Mean loss of the first 3 rows of a stage log (epoch,step,loss,...).
double first_steps_loss(const std::string& csv) {
  std::ifstream f(csv);
  std::string line;
  std::getline(f, line);
  double sum = 0;
  int n = 0;
  while (n < 3 && std::getline(f, line)) {
    std::stringstream ss(line);
    std::string epoch, step, loss;
    std::getline(ss, epoch, ',');
    std::getline(ss, step, ',');
    std::getline(ss, loss, ',');
    sum += std::stod(loss);
    ++n;
  }
  return n ? sum / n : 0;
}

TEST(TrainerTiny, StagesLearnAndBundleLocalizes) {
  test::TempDir tmp("trainer-learn");
  const std::string scene_dir = tmp.str("scene"), pre_dir = tmp.str("pretrain"), out = tmp.str("out");
  const std::string used = test::make_tiny_dataset(scene_dir, 11);
  test::make_tiny_dataset(pre_dir, 12, 2, 12);  // stage 0 never sees the scene being trained
  std::cout << "data: " << used << std::endl;

  trainer::JobConfig c = trainer::JobConfig::defaults("tiny");
  c.stage = trainer::Stage::kAll;
  c.datasets = {scene_dir};
  c.backbone_datasets = {pre_dir};
  c.out = out;
  c.scene = "town";
  c.seed = 3;
  c.threads = 2;
  c.progress = false;
  c.max_scans = 72;
  c.stage0.epochs = 2;  // a short pre-training is enough for the scene stages to learn
  const trainer::JobResult r = trainer::run_job(c);
  ASSERT_TRUE(std::filesystem::exists(r.backbone_path));
  ASSERT_TRUE(std::filesystem::exists(r.scene_path));
  for (const char* f : {"stage0_log.csv", "stage1_log.csv", "stage2_log.csv", "checkpoints/stage2.pt", "job.json"})
    EXPECT_TRUE(std::filesystem::exists(out + "/" + f)) << f;

  // Learning, as recorded by the trainer on the training data.
  const models::BundleManifest m = models::read_manifest(r.scene_path);
  const auto& s1 = m.training.at("stage1").at("train_metrics");
  const auto& s2 = m.training.at("train_metrics");
  const double t0 = s1["init"]["mean_t_err_m"], t1 = s1["final"]["mean_t_err_m"];
  const double c0 = s2["init"]["mean_coord_err_m"], c1 = s2["final"]["mean_coord_err_m"];
  std::cout << "stage 1 pose error " << t0 << " -> " << t1 << " m; stage 2 coord error " << c0 << " -> " << c1
            << " m\n";
  EXPECT_LT(t1, 0.5 * t0);
  EXPECT_LT(c1, 0.5 * c0);
  // Held out: the descriptor's pose error on the dataset's test drive (laterally offset, never
  // trained on) is recorded too, and what stage 1 learned carries to it.
  ASSERT_TRUE(s1["final"].contains("mean_t_err_m_heldout")) << s1.dump();
  EXPECT_GT(s1["final"]["heldout_scans"].get<int>(), 0);
  const double h0 = s1["init"]["mean_t_err_m_heldout"], h1 = s1["final"]["mean_t_err_m_heldout"];
  std::cout << "stage 1 held-out pose error " << h0 << " -> " << h1 << " m (median "
            << s1["final"]["median_t_err_m_heldout"].get<double>() << " m)\n";
  EXPECT_LT(h1, h0);
  EXPECT_LT(s1["final"]["mean_r_err_deg"].get<double>(), s1["init"]["mean_r_err_deg"].get<double>());
  EXPECT_TRUE(s1["final"].contains("mean_r_err_deg_heldout")) << s1.dump();
  EXPECT_TRUE(m.training.contains("final_losses"));
  EXPECT_TRUE(m.training.contains("config"));
  EXPECT_GT(m.coord_mean.norm(), 1.0);  // the scene is not centred on the origin

  // Independent check: the Localizer (solver included) on training scans.
  LocalizerOptions lo;
  lo.threads = 2;
  auto loc = Localizer::open(r.backbone_path, lo);
  const SceneInfo info = loc->load_scene(r.scene_path);
  EXPECT_EQ(info.scene, "town");
  const Dataset ds = load_dataset(scene_dir);
  int good = 0, total = 0;
  std::vector<double> errs;
  for (const Sequence* seq : ds.with_role("train"))
    for (std::size_t i = 0; i < seq->size(); i += 4) {
      const PointCloud cloud = seq->scan(i);
      const auto res = loc->localize({LocalizeQuery{"town", &cloud}});
      ++total;
      if (!res[0].ok) continue;
      const double e = translation_error(seq->T_world_lidar[i], res[0].solve.T_world_lidar);
      errs.push_back(e);
      good += e < 2.0;
    }
  std::cout << "localized " << good << "/" << total << " training scans within 2 m (median error " << median(errs)
            << " m)\n";
  // tiny on 60 scans learns the scene coarsely: 4 of 16 training scans within 2 m (median 4.4 m)
  // when this was written; an untrained model places none.
  EXPECT_GE(good, total / 5);

  // A scene of its own sizes on the same backbone and stage 1: a wider regressor predicting offsets
  // from the stage-1 pose head's placement (regressor_width, coord_prior). The bundle records both,
  // the prior alone already places the cells better than an untrained regressor, and it serves.
  trainer::JobConfig own = c;
  own.stage = trainer::Stage::k2;
  own.out = tmp.str("own-sizes");
  own.backbone = r.backbone_path;
  own.stage1_bundle = out + "/town.stage1.safetensors";
  own.stage2.epochs = 3;
  own.regressor_width = 48;
  own.coord_prior = "pose_head";
  const trainer::JobResult ro = trainer::run_job(own);
  const models::BundleManifest mo = models::read_manifest(ro.scene_path);
  EXPECT_EQ(mo.profile.regressor_width, 48);
  EXPECT_EQ(mo.profile.coord_prior, "pose_head");
  const double prior0 = mo.training.at("train_metrics")["init"]["mean_coord_err_m"];
  std::cout << "stage 2 init coord error: " << c0 << " m without a prior, " << prior0 << " m with the pose head's\n";
  EXPECT_LT(prior0, c0);
  EXPECT_EQ(loc->load_scene(ro.scene_path).scene, "town");
  const PointCloud first = ds.with_role("train").front()->scan(0);
  EXPECT_TRUE(loc->localize({LocalizeQuery{"town", &first}})[0].ok);
  own.global_head = trainer::GlobalHead::kLightloc;  // no pose head to place the cells
  EXPECT_NE(own.validate().find("coord_prior"), std::string::npos);

  // A warm restart (stage0_init) loads the checkpoint's weights strictly: the stage-0 checkpoint
  // fits, a stage-1 checkpoint (another network) or a missing file is a JobError. (Its effect on
  // the loss shows at the cpu profile's scale: bench/results/pretrain.md; the tiny one learns too
  // little in 2 epochs for a loss test.)
  trainer::JobConfig warm = c;
  warm.stage = trainer::Stage::k0;
  warm.out = tmp.str("warm");
  warm.stage0.epochs = 1;
  warm.stage0_init = out + "/checkpoints/stage0.pt";
  EXPECT_NO_THROW(trainer::run_job(warm));
  std::cout << "stage 0 first-steps loss: fresh " << first_steps_loss(out + "/stage0_log.csv") << ", warm restart "
            << first_steps_loss(warm.out + "/stage0_log.csv") << "\n";
  ASSERT_TRUE(std::filesystem::exists(out + "/checkpoints/stage1.pt"));
  warm.stage0_init = out + "/checkpoints/stage1.pt";
  warm.out = tmp.str("warm-stage1");
  EXPECT_THROW(trainer::run_job(warm), trainer::JobError);
  warm.stage0_init = tmp.str("missing.pt");
  warm.out = tmp.str("warm-missing");
  EXPECT_THROW(trainer::run_job(warm), trainer::JobError);
}

}  // namespace
}  // namespace reloc
