#include "reloc/models/profile.hpp"

#include <cmath>
#include <stdexcept>

namespace reloc::models {

using nlohmann::json;

json Profile::to_json_shape() const {
  return json{{"stem", stem},
              {"d", d},
              {"tokens", tokens},
              {"pose_layers", pose_layers},
              {"pose_dropout", pose_dropout},
              {"lfe_heads", lfe_heads},
              {"lfe_ffn_mult", lfe_ffn_mult},
              {"lfe_dropout", lfe_dropout},
              {"lfe_beta", lfe_beta},
              {"regressor_width", regressor_width},
              {"regressor_blocks", regressor_blocks},
              {"lightloc_hidden", lightloc_hidden},
              {"lightloc_dropout", lightloc_dropout},
              {"global_noise", global_noise},
              {"cell_xyz", cell_xyz},
              {"global_gain", global_gain},
              {"block_form", block_form},
              {"coord_prior", coord_prior}};
}

json Profile::to_json() const {
  json j = to_json_shape();
  j["name"] = name;
  j["max_cells"] = max_cells;
  return j;
}

namespace {
template <typename T>
void get(const json& j, const char* key, T& out) {
  if (!j.contains(key)) return;
  try {
    out = j.at(key).get<T>();
  } catch (const std::exception& e) {
    throw std::invalid_argument(std::string("profile field '") + key + "': " + e.what());
  }
}
}  // namespace

Profile Profile::from_json(const json& j) {
  if (!j.is_object()) throw std::invalid_argument("profile: expected a JSON object");
  Profile p;
  get(j, "name", p.name);
  get(j, "stem", p.stem);
  get(j, "d", p.d);
  get(j, "tokens", p.tokens);
  get(j, "pose_layers", p.pose_layers);
  get(j, "pose_dropout", p.pose_dropout);
  get(j, "lfe_heads", p.lfe_heads);
  get(j, "lfe_ffn_mult", p.lfe_ffn_mult);
  get(j, "lfe_dropout", p.lfe_dropout);
  get(j, "lfe_beta", p.lfe_beta);
  get(j, "regressor_width", p.regressor_width);
  get(j, "regressor_blocks", p.regressor_blocks);
  get(j, "lightloc_hidden", p.lightloc_hidden);
  get(j, "lightloc_dropout", p.lightloc_dropout);
  get(j, "global_noise", p.global_noise);
  get(j, "cell_xyz", p.cell_xyz);
  get(j, "global_gain", p.global_gain);
  get(j, "max_cells", p.max_cells);
  p.block_form = "relu_after_sum";  // manifests older than the field
  get(j, "block_form", p.block_form);
  get(j, "coord_prior", p.coord_prior);
  const std::string err = p.validate();
  if (!err.empty()) throw std::invalid_argument("profile: " + err);
  return p;
}

std::string Profile::validate() const {
  // Upper bounds keep a hostile manifest from asking for terabytes of parameters.
  auto bad = [](int v, int hi) { return v <= 0 || v > hi; };
  for (int i = 0; i < 4; ++i)
    if (bad(stem[i], 4096)) return "stem[" + std::to_string(i) + "] must be in 1..4096";
  if (bad(d, 8192)) return "d must be in 1..8192";
  if (bad(tokens, 4096)) return "tokens must be in 1..4096";
  if (pose_layers < 0 || pose_layers > 64) return "pose_layers must be in 0..64";
  if (bad(lfe_heads, 256) || d % lfe_heads != 0) return "lfe_heads must divide d";
  if (bad(lfe_ffn_mult, 16)) return "lfe_ffn_mult must be in 1..16";
  if (regressor_width < 0 || regressor_width > 16384) return "regressor_width must be in 0..16384";
  if (regressor_blocks < 0 || regressor_blocks > 64) return "regressor_blocks must be in 0..64";
  if (bad(lightloc_hidden[0], 16384) || bad(lightloc_hidden[1], 16384)) return "lightloc_hidden must be in 1..16384";
  for (float p : {pose_dropout, lfe_dropout, lightloc_dropout})
    if (!(p >= 0.f && p < 1.f)) return "dropout must be in [0, 1)";
  if (!(lfe_beta >= 0.f) || !(global_noise >= 0.f)) return "lfe_beta/global_noise must be >= 0";
  if (!(global_gain > 0.f && global_gain <= 1e4f)) return "global_gain must be in (0, 1e4]";
  if (block_form != "reference" && block_form != "relu_after_sum")
    return "block_form must be 'reference' or 'relu_after_sum'";
  if (coord_prior != "none" && coord_prior != "pose_head") return "coord_prior must be 'none' or 'pose_head'";
  if (coord_prior == "pose_head" && !cell_xyz) return "coord_prior 'pose_head' needs cell_xyz";
  if (max_cells < 0 || max_cells > 10000000) return "max_cells must be in 0..10000000 (0 = all)";
  return "";
}

Profile Profile::builtin(const std::string& name) {
  Profile p;  // defaults = paper
  p.name = name;
  if (name == "paper") return p;
  if (name == "cpu") {
    // Sized for >= 20 Hz end to end on 2 cores at ~25k voxels (bench/results/models.md).
    p.stem = {16, 32, 64, 128};
    p.d = 128;
    p.tokens = 64;
    p.lfe_heads = 2;  // head dim 64 as in `paper`: dim-16 heads ran ~10x below the GEMM rate
    p.regressor_width = 128;
    p.lightloc_hidden = {256, 128};
    p.cell_xyz = true;
    p.global_gain = std::sqrt(static_cast<float>(p.d));
    p.global_noise = 0.02f;  // 0.1 on a 32..128-d unit vector hid the position it carries
    // Demo-town scans reach ~2,000 cells. On the trained demo model 512 cells cost 0.02 m of mean
    // error against all cells and save ~30 ms per query; 256 cost 0.03 m (bench/results/models.md).
    p.max_cells = 512;
    return p;
  }
  if (name == "tiny") {
    p.stem = {8, 16, 32, 32};
    p.d = 32;
    p.tokens = 16;
    p.pose_layers = 2;
    p.lfe_heads = 4;
    p.regressor_width = 64;
    p.regressor_blocks = 2;
    p.lightloc_hidden = {32, 16};
    p.cell_xyz = true;
    p.global_gain = std::sqrt(static_cast<float>(p.d));
    p.global_noise = 0.02f;  // 0.1 on a 32..128-d unit vector hid the position it carries
    return p;
  }
  throw std::invalid_argument("unknown profile '" + name + "' (known: paper, cpu, tiny)");
}

std::vector<std::string> Profile::builtin_names() { return {"paper", "cpu", "tiny"}; }

}  // namespace reloc::models
