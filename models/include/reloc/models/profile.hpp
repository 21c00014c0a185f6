#pragma once
// Network sizes as data (stored in every bundle's manifest), not a compile-time switch.
// Built-ins: "paper" (the reference sizes, DESIGN.md section 3), "cpu" (sized for >= 20 Hz on
// 2 CPU cores), "tiny" (tests). Torch-free so tools and services can read manifests cheaply.
#include <array>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace reloc::models {

struct Profile {
  std::string name = "paper";
  std::array<int, 4> stem = {32, 64, 128, 256};  // conv1..conv4 outputs (strides 1, 2, 4, 8)
  int d = 512;  // res2 output = per-voxel feature dim (res1 keeps stem[3])
  int tokens = 128;  // K learnable tokens of the global embedding
  int pose_layers = 6;  // pose head: pose_layers x [Linear d, BN, ReLU, Dropout]
  float pose_dropout = 0.08f;
  int lfe_heads = 8;
  int lfe_ffn_mult = 4;
  float lfe_dropout = 0.1f;
  float lfe_beta = 0.1f;  // F + beta * normalize(f_E(F))
  int regressor_width = 0;  // c; 0 = input width (2d for the ReLoc head)
  int regressor_blocks = 3;
  std::array<int, 2> lightloc_hidden = {512, 256};
  float lightloc_dropout = 0.5f;
  float global_noise = 0.1f;  // N(0, sigma) added to the global descriptor while training
  // Residual blocks of the backbone encoder and the regressor. "reference" (the authors' code):
  // x + relu(branch(x)), the identity path never clipped and the backbone output signed.
  // "relu_after_sum": relu(x + branch(x)), what bundles written before this field used (a manifest
  // without the field reads as this, so they load unchanged).
  std::string block_form = "reference";
  // The (noisy) unit descriptor is multiplied by this in the regressor input. 1 in `paper`; sqrt(d)
  // in cpu/tiny, whose short-trained backbones give local features of much larger magnitude, so a
  // unit descriptor barely moved the first layer (tiny: 5.9 -> 3.3 m on training scans).
  float global_gain = 1.0f;
  // The regressor also sees each cell's mean LiDAR-frame xyz (divided by its output scale). Off in
  // `paper` (the reference relies on a backbone pre-trained on nuScenes to carry position); on in
  // `cpu`/`tiny`, whose backbones are pre-trained here for minutes: their stride-8 features do not
  // encode the cell's position well enough to learn scene coordinates in a CPU-sized budget.
  bool cell_xyz = false;
  // Where the regressor's output starts. "none" (the reference): it predicts each cell's scene
  // coordinate. "pose_head" (ReLoc head with cell_xyz only): the frozen stage-1 pose head's pose T
  // places each cell at T * cell_xyz and the regressor predicts the offset from there, so the rigid
  // map from LiDAR to scene need not be learned by an MLP (an ablation of issue #11).
  std::string coord_prior = "none";
  // Inference only (not part of the network's shape): at most this many stride-8 cells per scan go
  // through the LFE (as queries; keys and values are every cell) and the regressor, evenly spread
  // over the scan; 0 = all. Attention is quadratic in cells, so this bounds a query's cost on large
  // scans; LocalizerOptions::max_cells overrides it.
  int max_cells = 0;

  nlohmann::json to_json() const;
  // Throws std::invalid_argument naming the bad field (missing fields take the defaults above).
  static Profile from_json(const nlohmann::json& j);
  // Throws std::invalid_argument for an unknown name.
  static Profile builtin(const std::string& name);
  static std::vector<std::string> builtin_names();
  // Empty when consistent, else a message naming the bad field.
  std::string validate() const;
  // Same network shape (name ignored: a renamed profile with identical sizes is compatible).
  bool same_shape(const Profile& o) const { return to_json_shape() == o.to_json_shape(); }

 private:
  nlohmann::json to_json_shape() const;
};

}  // namespace reloc::models
