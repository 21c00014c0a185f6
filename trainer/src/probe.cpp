#include "probe.hpp"

#include <algorithm>

#include "reloc/trainer/job.hpp"
#include "stage_util.hpp"

namespace reloc::trainer {

namespace {

// Features [M, d] and labels [M, 3] of `scans` through the frozen backbone, 8 scans a pass.
std::pair<torch::Tensor, torch::Tensor> features_of(models::BackboneImpl& bb, const std::vector<PreparedScan>& scans,
                                                    torch::Device dev) {
  std::vector<torch::Tensor> f, l;
  for (std::size_t i0 = 0; i0 < scans.size(); i0 += 8) {
    InputBatch b;
    b.scans.assign(scans.begin() + static_cast<long>(i0),
                   scans.begin() + static_cast<long>(std::min(scans.size(), i0 + 8)));
    for (auto& [feats, labels] : backbone_features(bb, b, dev)) {
      f.push_back(feats);
      l.push_back(labels.narrow(1, 0, 3));
    }
  }
  return {torch::cat(f, 0).to(torch::kDouble), torch::cat(l, 0).to(torch::kDouble)};
}

double median_of(const torch::Tensor& v) {
  const torch::Tensor s = std::get<0>(v.sort());
  return s[s.numel() / 2].item<double>();
}

}  // namespace

FeatureProbe::FeatureProbe(const std::string& root, float voxel_size, int per_split) {
  const TrainSet set = load_train_set(root, 1, 0);
  if (set.scans.size() < 2) throw JobError("probe dataset '" + root + "': needs at least 2 training scans");
  // Split: the first training traversal fits, the others test; one traversal: halves.
  std::vector<std::size_t> a, b;
  for (std::size_t i = 0; i < set.scans.size(); ++i) {
    const bool first = set.sequences.size() > 1 ? set.scans[i].seq == 0 : i < set.scans.size() / 2;
    (first ? a : b).push_back(i);
  }
  auto take = [&](const std::vector<std::size_t>& idx, std::vector<PreparedScan>& out) {
    const std::size_t n = std::min<std::size_t>(idx.size(), static_cast<std::size_t>(per_split));
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = idx[k * idx.size() / n];
      out.push_back(prepare_scan(set.cloud(i), set.scans[i].T_world_lidar, set.coord_mean, voxel_size, Augmentation{}));
    }
  };
  take(a, fit_);
  take(b, test_);
}

nlohmann::json FeatureProbe::measure(models::BackboneImpl& bb, torch::Device dev) const {
  torch::NoGradGuard ng;
  auto [xf, yf] = features_of(bb, fit_, dev);
  auto [xt, yt] = features_of(bb, test_, dev);
  // Nearest neighbour in feature space (cosine): each test cell takes the world coordinate of the
  // most similar fit cell. Good when features are distinctive and repeatable across drives.
  const int64_t n_test = std::min<int64_t>(xt.size(0), 4000);
  const torch::Tensor pick = torch::linspace(0, static_cast<double>(xt.size(0) - 1), n_test).to(torch::kLong);
  namespace F = torch::nn::functional;
  const torch::Tensor a = F::normalize(xf.to(torch::kFloat), F::NormalizeFuncOptions().dim(1));
  const torch::Tensor q = F::normalize(xt.index_select(0, pick).to(torch::kFloat), F::NormalizeFuncOptions().dim(1));
  std::vector<torch::Tensor> nn;
  for (int64_t r = 0; r < n_test; r += 512) {
    const int64_t m = std::min<int64_t>(512, n_test - r);
    nn.push_back(q.narrow(0, r, m).mm(a.t()).argmax(1));
  }
  const torch::Tensor pred = yf.index_select(0, torch::cat(nn));
  const torch::Tensor truth = yt.index_select(0, pick);
  const torch::Tensor err = (pred - truth).pow(2).sum(1).sqrt();
  const torch::Tensor err0 = (truth - yf.mean(0, true)).pow(2).sum(1).sqrt();
  const double within2 = err.lt(2.0).to(torch::kDouble).mean().item<double>();
  return {{"probe_median_m", median_of(err)},
          {"probe_within_2m", within2},
          {"constant_median_m", median_of(err0)},
          {"fit_cells", a.size(0)},
          {"test_cells", n_test}};
}

}  // namespace reloc::trainer
