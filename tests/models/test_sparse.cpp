// Sparse tensors and convolutions: kernel maps against brute force, convs against dense conv3d,
// gradients against finite differences, the fused inference kernel against the autograd path.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <random>
#include <set>

#include "reloc/models/sparse.hpp"

using namespace reloc::models;

namespace {

// Random occupied cells of a G^3 grid (sorted, unique), optionally in two batches.
torch::Tensor random_coords(int grid, double occupancy, int batches, unsigned seed) {
  std::mt19937 rng(seed);
  std::bernoulli_distribution occ(occupancy);
  std::vector<int32_t> v;
  for (int b = 0; b < batches; ++b)
    for (int x = 0; x < grid; ++x)
      for (int y = 0; y < grid; ++y)
        for (int z = 0; z < grid; ++z)
          if (occ(rng)) v.insert(v.end(), {b, x - grid / 2, y - grid / 2, z - grid / 2});
  return torch::from_blob(v.data(), {int64_t(v.size() / 4), 4}, torch::kInt32).clone();
}

std::set<std::pair<int64_t, int64_t>> pairs(const KernelMap& km, int k) {
  std::set<std::pair<int64_t, int64_t>> s;
  for (std::size_t i = 0; i < km.in_cpu[k].size(); ++i) s.insert({km.in_cpu[k][i], km.out_cpu[k][i]});
  return s;
}

}  // namespace

TEST(Sparse, CoarseCoordsAreFloorDivisionSortedUnique) {
  const torch::Tensor c1 = random_coords(9, 0.3, 2, 1);
  CoordContext ctx(c1, 2, torch::kCPU);
  const torch::Tensor c4 = ctx.coords(4);
  std::set<std::array<int, 4>> expect;
  auto a = c1.accessor<int32_t, 2>();
  auto fl = [](int v) { return v >= 0 ? v / 4 : -((-v + 3) / 4); };
  for (int64_t i = 0; i < c1.size(0); ++i) expect.insert({a[i][0], fl(a[i][1]), fl(a[i][2]), fl(a[i][3])});
  ASSERT_EQ(c4.size(0), int64_t(expect.size()));
  auto b = c4.accessor<int32_t, 2>();
  int64_t i = 0;
  for (const auto& e : expect) {  // std::set order == lexicographic order
    for (int j = 0; j < 4; ++j) EXPECT_EQ(b[i][j], e[j]);
    ++i;
  }
  const auto off = ctx.batch_offsets(4);
  ASSERT_EQ(off.size(), 3u);
  for (int64_t r = off[1]; r < off[2]; ++r) EXPECT_EQ(b[r][0], 1);
}

TEST(Sparse, KernelMapsMatchBruteForce) {
  const torch::Tensor c1 = random_coords(10, 0.25, 2, 2);
  CoordContext ctx(c1, 2, torch::kCPU);
  struct Case {
    int in_s, out_s, k;
  };
  for (const Case& c : {Case{1, 1, 3}, Case{1, 2, 3}, Case{2, 4, 3}, Case{2, 2, 1}, Case{2, 2, 3}, Case{1, 2, 1}}) {
    const KernelMap& km = ctx.kernel_map(c.in_s, c.out_s, c.k);
    const KernelMap bf = brute_force_kernel_map(ctx.coords(c.in_s), ctx.coords(c.out_s), c.k, c.out_s != c.in_s);
    ASSERT_EQ(km.in_cpu.size(), bf.in_cpu.size());
    EXPECT_EQ(km.total_pairs, bf.total_pairs);
    for (std::size_t k = 0; k < km.in_cpu.size(); ++k) {
      EXPECT_EQ(pairs(km, int(k)), pairs(bf, int(k))) << "stride " << c.in_s << "->" << c.out_s << " k" << k;
      // Same order too: sorted by output row (the scatter's order, so results are reproducible).
      EXPECT_EQ(km.out_cpu[k], bf.out_cpu[k]) << "stride " << c.in_s << "->" << c.out_s << " k" << k;
      EXPECT_EQ(km.in_cpu[k], bf.in_cpu[k]) << "stride " << c.in_s << "->" << c.out_s << " k" << k;
    }
  }
  // Cached: the same object comes back.
  EXPECT_EQ(&ctx.kernel_map(1, 2, 3), &ctx.kernel_map(1, 2, 3));
}

TEST(Sparse, RejectsUnsortedAndOutOfRange) {
  torch::Tensor c = torch::tensor({0, 1, 0, 0, 0, 0, 0, 0}, torch::kInt32).view({2, 4});
  EXPECT_THROW(CoordContext(c, 1, torch::kCPU), std::invalid_argument);
  torch::Tensor far = torch::tensor({0, 1 << 20, 0, 0}, torch::kInt32).view({1, 4});
  EXPECT_THROW(CoordContext(far, 1, torch::kCPU), std::invalid_argument);
}

// Dense reference: scatter to a grid, conv3d, read back at the output coordinates.
void compare_dense(int ksize, int stride) {
  torch::manual_seed(3);
  const int G = 8;
  torch::Tensor c1 = random_coords(G, 0.3, 1, 4);
  c1.select(1, 1).add_(G / 2);  // shift to 0..G-1 for the dense grid
  c1.select(1, 2).add_(G / 2);
  c1.select(1, 3).add_(G / 2);
  auto ctx = std::make_shared<CoordContext>(c1, 1, torch::kCPU);
  const int cin = 5, cout = 7;
  SparseConv3d conv(cin, cout, ksize, stride);
  conv->fused = false;
  const torch::Tensor f = torch::randn({c1.size(0), cin});
  const SparseTensor y = conv->forward({f, 1, ctx});

  torch::Tensor dense = torch::zeros({1, cin, G, G, G});
  auto a = c1.accessor<int32_t, 2>();
  for (int64_t i = 0; i < c1.size(0); ++i)
    dense.index_put_({0, torch::indexing::Slice(), a[i][1], a[i][2], a[i][3]}, f[i]);
  const int K = ksize * ksize * ksize;
  torch::Tensor w = torch::empty({cout, cin, ksize, ksize, ksize});
  for (int k = 0; k < K; ++k)
    w.index_put_(
        {torch::indexing::Slice(), torch::indexing::Slice(), k / (ksize * ksize), (k / ksize) % ksize, k % ksize},
        conv->weight[k].t());
  const torch::Tensor ref = torch::conv3d(dense, w, conv->bias, stride, ksize / 2);
  const torch::Tensor oc = y.coords();
  auto o = oc.accessor<int32_t, 2>();
  ASSERT_EQ(y.feats.size(0), oc.size(0));
  for (int64_t i = 0; i < oc.size(0); ++i) {
    const torch::Tensor r = ref.index({0, torch::indexing::Slice(), o[i][1], o[i][2], o[i][3]});
    EXPECT_TRUE(torch::allclose(y.feats[i], r, 1e-5, 1e-5)) << "row " << i;
  }
}

TEST(Sparse, SubmanifoldK3MatchesDense) { compare_dense(3, 1); }
TEST(Sparse, StridedK3MatchesDense) { compare_dense(3, 2); }
TEST(Sparse, PointwiseK1MatchesDense) { compare_dense(1, 1); }

TEST(Sparse, GradientsMatchFiniteDifferences) {
  torch::manual_seed(5);
  const torch::Tensor c1 = random_coords(5, 0.4, 1, 6);
  CoordContext ctx(c1, 1, torch::kCPU);
  for (int out_s : {1, 2}) {
    const KernelMap& km = ctx.kernel_map(1, out_s, 3);
    auto opt = torch::TensorOptions().dtype(torch::kFloat64).requires_grad(true);
    torch::Tensor f = torch::randn({c1.size(0), 2}, opt.requires_grad(false)).requires_grad_(true);
    torch::Tensor w = torch::randn({27, 2, 3}, torch::kFloat64).requires_grad_(true);
    torch::Tensor b = torch::randn({3}, torch::kFloat64).requires_grad_(true);
    const torch::Tensor r = torch::randn({km.num_out, 3}, torch::kFloat64);
    auto loss = [&] { return (sparse_conv(f, km, w, b) * r).sum(); };
    loss().backward();
    const double eps = 1e-6;
    torch::NoGradGuard ng;
    for (torch::Tensor* t : {&f, &w, &b}) {
      torch::Tensor flat = t->view({-1});
      const torch::Tensor g = t->grad().view({-1});
      for (int64_t i = 0; i < flat.numel(); i += std::max<int64_t>(1, flat.numel() / 40)) {
        const double v = flat[i].item<double>();
        flat[i] = v + eps;
        const double up = loss().item<double>();
        flat[i] = v - eps;
        const double dn = loss().item<double>();
        flat[i] = v;
        EXPECT_NEAR(g[i].item<double>(), (up - dn) / (2 * eps), 1e-6) << "stride " << out_s << " elem " << i;
      }
    }
  }
}

TEST(Sparse, FusedKernelEqualsAutogradPath) {
  torch::manual_seed(7);
  const torch::Tensor c1 = random_coords(16, 0.2, 2, 8);
  auto ctx = std::make_shared<CoordContext>(c1, 2, torch::kCPU);
  for (auto [k, s] : {std::pair{3, 1}, std::pair{3, 2}, std::pair{1, 1}}) {
    SparseConv3d conv(24, 40, k, s);
    const torch::Tensor f = torch::randn({c1.size(0), 24});
    const KernelMap& km = ctx->kernel_map(1, s, k);
    torch::NoGradGuard ng;
    const torch::Tensor a = sparse_conv(f, km, conv->weight, conv->bias);
    const torch::Tensor b = sparse_conv_fused(f, km, conv->weight, conv->bias);
    EXPECT_EQ((a - b).abs().max().item<float>(), 0.f) << "k" << k << " s" << s;
  }
}
