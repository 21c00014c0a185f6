// Module output shapes, parameter counts, losses against hand-computed values, profiles as data.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <atomic>
#include <cmath>
#include <random>

#include "reloc/models/networks.hpp"
#include "reloc/models/threads.hpp"

using namespace reloc::models;

namespace {

// Two LiDAR-like scans (points on a ground plane and a wall), voxelized at 0.25 m.
std::vector<reloc::VoxelGrid> two_scans() {
  std::vector<reloc::VoxelGrid> out;
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-12.f, 12.f);
  for (int s = 0; s < 2; ++s) {
    std::vector<Eigen::Vector3f> pts;
    for (int i = 0; i < 3000 + 1000 * s; ++i) {
      pts.emplace_back(u(rng), u(rng), -1.7f + 0.02f * u(rng));
      pts.emplace_back(8.f + 0.02f * u(rng), u(rng), 0.2f * (u(rng) + 12.f));
    }
    out.push_back(reloc::voxelize(pts, 0.25f));
  }
  return out;
}

}  // namespace

TEST(Networks, PaperBackboneHas15_8MParameters) {
  Backbone bb(Profile::builtin("paper"));
  const double n = static_cast<double>(count_parameters(*bb));
  EXPECT_NEAR(n / 15.8e6, 1.0, 0.01) << n;
}

TEST(Networks, ProfileJsonRoundTripAndValidation) {
  for (const auto& name : Profile::builtin_names()) {
    const Profile p = Profile::builtin(name);
    const Profile q = Profile::from_json(p.to_json());
    EXPECT_EQ(p.to_json(), q.to_json());
    EXPECT_TRUE(p.same_shape(q));
    EXPECT_EQ(p.validate(), "");
  }
  EXPECT_FALSE(Profile::builtin("cpu").same_shape(Profile::builtin("tiny")));
  nlohmann::json bad = Profile::builtin("tiny").to_json();
  bad["lfe_heads"] = 5;  // does not divide d = 32
  EXPECT_THROW(Profile::from_json(bad), std::invalid_argument);
  bad = Profile::builtin("tiny").to_json();
  bad["d"] = "wide";
  try {
    Profile::from_json(bad);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'d'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(Profile::builtin("huge"), std::invalid_argument);
}

TEST(Networks, EveryModuleOutputShape) {
  torch::manual_seed(1);
  const Profile p = Profile::builtin("tiny");
  auto grids = two_scans();
  const SparseTensor x = make_input({&grids[0], &grids[1]}, torch::kCPU);
  ASSERT_EQ(x.feats.size(1), 3);
  Backbone bb(p);
  const SparseTensor f = bb->forward(x);
  EXPECT_EQ(f.stride, 8);
  EXPECT_EQ(f.feats.size(1), p.d);
  EXPECT_EQ(f.feats.size(0), f.coords().size(0));
  const Offsets off = f.offsets();
  ASSERT_EQ(off.size(), 3u);
  // Row order at stride 8 = pool_to_stride order, per scan.
  for (int b = 0; b < 2; ++b) {
    const auto cells = reloc::pool_to_stride(grids[b].coords, 8);
    ASSERT_EQ(int64_t(cells.coords.size()), off[b + 1] - off[b]);
    auto c = f.coords().accessor<int32_t, 2>();
    for (std::size_t i = 0; i < cells.coords.size(); ++i)
      for (int j = 0; j < 3; ++j) ASSERT_EQ(c[off[b] + int64_t(i)][j + 1], cells.coords[i][j]);
  }
  SceneModel reloc_head(p, "reloc", true, 0);
  const torch::Tensor cx = torch::randn({f.feats.size(0), 3}) * 20;  // cells' LiDAR points
  const torch::Tensor g = reloc_head->global->forward(f.feats, off);
  EXPECT_EQ(g.sizes(), (std::vector<int64_t>{2, p.d}));
  const PoseOutput po = reloc_head->pose->forward(g);
  EXPECT_EQ(po.t.sizes(), (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(po.logq.sizes(), (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(reloc_head->proj->forward(g).sizes(), (std::vector<int64_t>{2, p.d / 2}));
  EXPECT_EQ(reloc_head->lfe->forward(f.feats, off).sizes(), f.feats.sizes());
  EXPECT_EQ(reloc_head->forward(f.feats, off, cx, 0.1).sizes(), (std::vector<int64_t>{f.feats.size(0), 3}));
  SceneModel ll(p, "lightloc", false, 25);
  EXPECT_EQ(ll->descriptor(f.feats, off).sizes(), (std::vector<int64_t>{2, 25}));
  EXPECT_EQ(ll->forward(f.feats, off, cx).sizes(), (std::vector<int64_t>{f.feats.size(0), 3}));
  const torch::Tensor ri = regressor_input(g, f.feats, off);
  EXPECT_EQ(ri.sizes(), (std::vector<int64_t>{f.feats.size(0), 2 * p.d}));
  // The global part is unit length and identical on every row of a scan.
  EXPECT_NEAR(ri[0].narrow(0, 0, p.d).norm().item<float>(), 1.f, 1e-5);
  EXPECT_TRUE(torch::equal(ri[off[1]].narrow(0, 0, p.d), ri[off[2] - 1].narrow(0, 0, p.d)));
  // Gradients reach the backbone in training.
  // A cell_xyz profile needs the cells' points; without them it says so instead of guessing.
  if (p.cell_xyz) {
    EXPECT_THROW(reloc_head->forward(f.feats, off, torch::Tensor()), std::invalid_argument);
  }
  const torch::Tensor loss = reloc_head->forward(f.feats, off, cx).abs().mean();
  loss.backward();
  EXPECT_TRUE(bb->conv1->weight.grad().defined());
  EXPECT_GT(bb->conv1->weight.grad().abs().sum().item<float>(), 0.f);
}

TEST(Networks, LfeAddsBetaTimesUnitVector) {
  torch::manual_seed(2);
  Lfe lfe(16, 4, 4, 0.0f, 0.1f);
  lfe->eval();
  const torch::Tensor f = torch::randn({10, 16});
  const torch::Tensor y = lfe->forward(f, {0, 4, 10});
  EXPECT_TRUE(torch::allclose((y - f).norm(2, 1), torch::full({10}, 0.1f), 1e-5, 1e-6));
}

// Stage 2 asks the LFE for the sampled rows only: they must be exactly the full pass's rows, and
// their gradients must reach the parameters (keys and values come from every cell).
TEST(Networks, LfeSelectedRowsEqualFullOutputRows) {
  torch::manual_seed(6);
  Lfe lfe(32, 2, 4, 0.1f, 0.1f);
  lfe->eval();
  const torch::Tensor f = torch::randn({50, 32});
  const Offsets off = {0, 20, 50};
  const std::vector<torch::Tensor> rows = {torch::tensor({3, 0, 19}, torch::kInt64),
                                           torch::tensor({29, 5}, torch::kInt64)};
  const torch::Tensor full = lfe->forward(f, off).detach();
  const torch::Tensor part = lfe->forward(f, off, rows);
  ASSERT_EQ(part.size(0), 5);
  EXPECT_TRUE(torch::allclose(part, full.index_select(0, torch::tensor({3, 0, 19, 49, 25})), 1e-5, 1e-6));
  part.sum().backward();
  EXPECT_GT(lfe->attn->in_proj_weight.grad().abs().sum().item<float>(), 0.f);

  EXPECT_THROW(lfe->forward(f, off, {rows[0]}), std::invalid_argument);
  EXPECT_THROW(lfe->forward(f, off, {rows[0], torch::tensor({30}, torch::kInt64)}), std::invalid_argument);
  SceneModel no_lfe(Profile::builtin("tiny"), "reloc", false, 0);
  const torch::Tensor g = torch::randn({50, no_lfe->profile.d});
  EXPECT_TRUE(torch::equal(no_lfe->local(g, off, rows), g.index_select(0, torch::tensor({3, 0, 19, 49, 25}))));
  EXPECT_THROW(no_lfe->local(g, off, {rows[0], torch::tensor({30}, torch::kInt64)}), std::invalid_argument);
}

TEST(Networks, BarlowTwinsHandComputed) {
  const torch::Tensor z1 = torch::tensor({{1.0, 2.0}, {-1.0, -2.0}}, torch::kFloat64);
  const torch::Tensor z2 = torch::tensor({{1.0, -1.0}, {-1.0, 1.0}}, torch::kFloat64);
  const double lambda = 5e-3;
  // Standardised (biased var, eps 1e-5): z1 -> +-s0, +-s1; z2 -> +-s; C = [[s0 s, -s0 s], [s1 s, -s1 s]].
  const double s0 = 1 / std::sqrt(1 + 1e-5), s1 = 2 / std::sqrt(4 + 1e-5), s = 1 / std::sqrt(1 + 1e-5);
  const double expect =
      std::pow(1 - s0 * s, 2) + std::pow(1 + s1 * s, 2) + lambda * (std::pow(s0 * s, 2) + std::pow(s1 * s, 2));
  EXPECT_NEAR(barlow_twins_loss(z1, z2, lambda).item<double>(), expect, 1e-9);
  EXPECT_NEAR(expect, 4.01, 1e-3);
  EXPECT_NEAR(barlow_twins_loss(z1, z1, lambda).item<double>(),
              std::pow(1 - s0 * s0, 2) + std::pow(1 - s1 * s1, 2) + lambda * 2 * std::pow(s0 * s1, 2), 1e-9);
}

TEST(Networks, PoseAndLightLocLosses) {
  PoseOutput p{torch::zeros({2, 3}), torch::zeros({2, 3})};
  const torch::Tensor t = torch::ones({2, 3}), q = torch::full({2, 3}, 0.01f);
  EXPECT_NEAR(pose_loss(p, t, q).item<float>(), 1.0f + 100 * 0.01f, 1e-5);
  // Uniform logits: CE = log C whatever the smoothing.
  const torch::Tensor logits = torch::zeros({3, 4});
  const torch::Tensor labels = torch::tensor({0, 1, 3}, torch::kInt64);
  EXPECT_NEAR(lightloc_loss(logits, labels).item<float>(), std::log(4.f), 1e-5);
  // Confident correct logits: smoothing keeps the loss above zero.
  const torch::Tensor sure = torch::eye(4).narrow(0, 0, 3) * 20;
  EXPECT_GT(lightloc_loss(sure, torch::tensor({0, 1, 2}, torch::kInt64)).item<float>(), 0.5f);
}

TEST(Networks, LfeAttentionEqualsTorchMultiheadAttention) {
  torch::manual_seed(4);
  Lfe lfe(32, 4, 4, 0.1f, 0.1f);
  lfe->eval();
  torch::NoGradGuard ng;
  const torch::Tensor x = torch::randn({20, 32});
  const torch::Tensor xs = x.unsqueeze(1);
  const torch::Tensor ref = std::get<0>(lfe->attn->forward(xs, xs, xs, torch::Tensor(), false)).squeeze(1);
  EXPECT_TRUE(torch::allclose(lfe->self_attention(x), ref, 1e-5, 1e-5));
}

// Inference splits rows over the compute threads (map_rows); training runs one block. Both must
// give the same numbers, and an error inside a worker must reach the caller.
TEST(Networks, RowParallelInferenceEqualsOneBlock) {
  set_compute_threads(2);
  torch::manual_seed(5);
  Lfe lfe(32, 2, 4, 0.1f, 0.1f);
  Regressor reg(48, 32, 2);
  lfe->eval();
  reg->eval();
  const torch::Tensor f = torch::randn({300, 32});
  const torch::Tensor r = torch::randn({300, 48});
  const Offsets off = {0, 170, 300};
  const torch::Tensor lfe_one = lfe->forward(f, off).detach(), reg_one = reg->forward(r).detach();
  torch::NoGradGuard ng;
  EXPECT_TRUE(torch::allclose(lfe->forward(f, off), lfe_one, 1e-5, 1e-5));
  EXPECT_TRUE(torch::allclose(reg->forward(r), reg_one, 1e-5, 1e-5));

  std::atomic<int> calls{0};
  const torch::Tensor x = torch::arange(300, torch::kFloat32).unsqueeze(1);
  const torch::Tensor y = map_rows(x, [&](const torch::Tensor& b) {
    ++calls;
    return b * 2;
  });
  EXPECT_EQ(calls, 2);  // two threads, 150 rows each
  EXPECT_TRUE(torch::equal(y, x * 2));
  EXPECT_THROW(map_rows(x,
                        [](const torch::Tensor& b) -> torch::Tensor {
                          if (b[0].item<float>() > 0) throw std::runtime_error("second block");
                          return b;
                        }),
               std::runtime_error);
}

// coord_prior "pose_head": the output is the pose head's T * cell_xyz plus the regressor's offset.
// With the offset zeroed and the pose head set to a 90 deg yaw and t = (1, 2, 3), each cell lands
// where that pose puts it; the pose head gets no gradient (it is stage 1's, frozen).
TEST(Networks, PoseHeadCoordinatePriorPlacesCellsByThePose) {
  Profile p = Profile::builtin("tiny");
  p.coord_prior = "pose_head";
  EXPECT_EQ(p.validate(), "");
  SceneModel sm(p, "reloc", false, 0);
  sm->eval();
  ASSERT_TRUE(sm->xyz_scale.defined());
  {
    torch::NoGradGuard ng;
    sm->regressor->head3->weight.zero_();
    sm->regressor->head3->bias.zero_();
    sm->pose->fc_t->weight.zero_();
    sm->pose->fc_t->bias.copy_(torch::tensor({1.f, 2.f, 3.f}));
    sm->pose->fc_q->weight.zero_();
    sm->pose->fc_q->bias.copy_(torch::tensor({0.f, 0.f, static_cast<float>(M_PI / 4)}));  // log q of 90 deg yaw
  }
  const Offsets off = {0, 2, 3};
  const torch::Tensor feats = torch::randn({3, p.d});
  const torch::Tensor xyz = torch::tensor({{1.f, 0.f, 0.f}, {0.f, 1.f, 0.f}, {2.f, 0.f, 1.f}});
  const torch::Tensor want = torch::tensor({{1.f, 3.f, 3.f}, {0.f, 2.f, 3.f}, {1.f, 4.f, 4.f}});
  EXPECT_TRUE(torch::allclose(sm->forward(feats, off, xyz), want, 1e-5, 1e-5)) << sm->forward(feats, off, xyz);

  sm->train();
  sm->pose->eval();
  const torch::Tensor out = sm->regress(sm->descriptor(feats, off), sm->local(feats, off), off, xyz);
  out.sum().backward();
  EXPECT_FALSE(sm->pose->fc_t->bias.grad().defined());
  EXPECT_TRUE(sm->regressor->head3->bias.grad().defined());

  // The angle between two log-quaternion rotations: 90 deg yaw against none, 30 deg against 20.
  const float h = static_cast<float>(M_PI / 360);  // log q per degree of yaw
  const torch::Tensor a = torch::tensor({{0.f, 0.f, 90 * h}, {0.f, 0.f, 30 * h}});
  const torch::Tensor b = torch::tensor({{0.f, 0.f, 0.f}, {0.f, 0.f, 20 * h}});
  EXPECT_TRUE(torch::allclose(rotation_angle_deg(a, b), torch::tensor({90.f, 10.f}), 1e-3, 1e-3));

  p.cell_xyz = false;
  EXPECT_NE(p.validate().find("needs cell_xyz"), std::string::npos);
  p.cell_xyz = true;
  EXPECT_THROW(SceneModel(p, "lightloc", false, 4), std::invalid_argument);
  p.coord_prior = "map";
  EXPECT_NE(p.validate().find("coord_prior"), std::string::npos);
}
