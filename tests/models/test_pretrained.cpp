// The shipped scene-agnostic backbone (models/pretrained/, made by scripts/pretrain-backbone):
// its bytes match the recorded SHA-256, it loads as a backbone of the built-in profile it names,
// its manifest says how it was trained (stage 0 with a probe, no machine paths), and it runs.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include "reloc/io/sha256.hpp"
#include "reloc/core/voxelize.hpp"
#include "reloc/models/model_io.hpp"

using namespace reloc::models;
namespace fs = std::filesystem;

namespace {

fs::path pretrained_dir() {
  const char* src = std::getenv("RELOC_SOURCE_DIR");
  return fs::path(src ? src : ".") / "models" / "pretrained";
}

}  // namespace

TEST(Pretrained, CpuBackboneIsShipped) {
  EXPECT_TRUE(fs::exists(pretrained_dir() / "backbone-cpu.safetensors")) << pretrained_dir();
}

TEST(Pretrained, EveryShippedBackboneMatchesItsHashLoadsAndRuns) {
  int checked = 0;
  for (const auto& e : fs::directory_iterator(pretrained_dir())) {
    if (e.path().extension() != ".safetensors") continue;
    SCOPED_TRACE(e.path().filename().string());
    const fs::path sum = e.path().string() + ".sha256";
    ASSERT_TRUE(fs::exists(sum)) << "no recorded hash beside the weights";
    std::ifstream in(sum);
    std::string want, name;
    in >> want >> name;
    EXPECT_EQ(name, e.path().filename().string());
    EXPECT_EQ(reloc::sha256_file_hex(e.path().string()), want) << "weights differ from their recorded SHA-256";

    BackboneBundle bb = load_backbone(e.path().string());
    EXPECT_EQ(bb.manifest.kind, "backbone");
    const Profile builtin = Profile::builtin(bb.manifest.profile.name);
    EXPECT_TRUE(bb.manifest.profile.same_shape(builtin)) << "shape differs from built-in " << builtin.name;
    EXPECT_EQ(e.path().filename().string(), "backbone-" + builtin.name + ".safetensors");
    // How it was made travels with it, without the paths of the machine that made it.
    ASSERT_TRUE(bb.manifest.training.contains("probe"));
    EXPECT_FALSE(bb.manifest.training["probe"]["epochs"].empty());
    EXPECT_EQ(bb.manifest.training.dump().find("/work/"), std::string::npos);
    EXPECT_EQ(bb.manifest.training.dump().find("/home/"), std::string::npos);

    // A plane + wall scan goes through with finite, non-constant features.
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u(-12.f, 12.f);
    std::vector<Eigen::Vector3f> pts;
    for (int i = 0; i < 4000; ++i) {
      pts.emplace_back(u(rng), u(rng), -1.7f + 0.02f * u(rng));
      pts.emplace_back(8.f + 0.02f * u(rng), u(rng), 0.2f * (u(rng) + 12.f));
    }
    const reloc::VoxelGrid g = reloc::voxelize(pts, bb.manifest.voxel_size);
    torch::NoGradGuard ng;
    const SparseTensor f = bb.net->forward(make_input({&g}, torch::kCPU));
    ASSERT_GT(f.feats.size(0), 0);
    EXPECT_EQ(f.feats.size(1), builtin.d);
    EXPECT_TRUE(torch::isfinite(f.feats).all().item<bool>());
    EXPECT_GT(f.feats.std().item<double>(), 1e-4);
    ++checked;
  }
  EXPECT_GE(checked, 1);
}
