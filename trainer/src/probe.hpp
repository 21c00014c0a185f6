#pragma once
// The backbone probe of stage 0: do frozen stride-8 features carry place? Each cell of a held-out
// scene's second traversal takes the world coordinate of its nearest neighbour (cosine, in feature
// space) among the cells of the first traversal (another drive through the same streets, the other
// way). Reported: median error and the fraction within 2 m; a constant predictor's error is the
// floor to beat. Included only by trainer/src/stage0.cpp.
#include <torch/torch.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "data.hpp"
#include "reloc/models/networks.hpp"

namespace reloc::trainer {

class FeatureProbe {
 public:
  // Up to `scans_per_split` evenly spread scans of each split; throws JobError when the scene has
  // fewer than 2 training scans.
  FeatureProbe(const std::string& dataset_root, float voxel_size, int scans_per_split = 24);
  // {"probe_median_m", "probe_within_2m", "constant_median_m", "fit_cells", "test_cells"}.
  nlohmann::json measure(models::BackboneImpl& backbone, torch::Device dev) const;

 private:
  std::vector<PreparedScan> fit_, test_;
};

}  // namespace reloc::trainer
