#include <cmath>
#include <stdexcept>

#include "reloc/models/networks.hpp"
#include "reloc/models/threads.hpp"

namespace reloc::models {

namespace F = torch::nn::functional;

namespace {

torch::Tensor counts_of(const Offsets& off, torch::Device dev) {
  std::vector<int64_t> c(off.size() - 1);
  for (std::size_t b = 0; b + 1 < off.size(); ++b) c[b] = off[b + 1] - off[b];
  return torch::tensor(c, torch::kInt64).to(dev);
}

void check(const torch::Tensor& feats, const Offsets& off, int64_t d, const char* who) {
  if (feats.dim() != 2 || feats.size(1) != d)
    throw std::invalid_argument(std::string(who) + ": features must be [N, " + std::to_string(d) + "]");
  if (off.size() < 2 || off.front() != 0 || off.back() != feats.size(0))
    throw std::invalid_argument(std::string(who) + ": offsets must span the feature rows");
}

// Regressor residual block: c -> c -> 2c -> c (ReLU between), joined to the identity as
// x + relu(branch) ("reference") or relu(x + branch) ("relu_after_sum").
struct ResBlockImpl : torch::nn::Module {
  ResBlockImpl(int c, bool reference_form)
      : fc1(register_module("fc1", torch::nn::Linear(c, c))),
        fc2(register_module("fc2", torch::nn::Linear(c, 2 * c))),
        fc3(register_module("fc3", torch::nn::Linear(2 * c, c))),
        reference(reference_form) {}
  torch::Tensor forward(const torch::Tensor& x) {
    const torch::Tensor branch = fc3(torch::relu(fc2(torch::relu(fc1(x)))));
    return reference ? x + torch::relu(branch) : torch::relu(x + branch);
  }
  torch::nn::Linear fc1, fc2, fc3;
  bool reference;
};
TORCH_MODULE(ResBlock);

// timm's trunc_normal_(std) (a = -2, b = 2 absolute, as the reference calls it): inverse-CDF
// sampling; libtorch 1.13's C++ init has no truncated normal.
void trunc_normal(torch::Tensor w, double std_dev, double a = -2.0, double b = 2.0) {
  const auto cdf = [](double x) { return 0.5 * (1.0 + std::erf(x / std::sqrt(2.0))); };
  const double lo = cdf(a / std_dev), hi = cdf(b / std_dev);
  w.uniform_(2 * lo - 1, 2 * hi - 1).erfinv_().mul_(std_dev * std::sqrt(2.0)).clamp_(a, b);
}

}  // namespace

GlobalEmbeddingImpl::GlobalEmbeddingImpl(int d, int k) {
  tokens = register_parameter("tokens", torch::randn({k, d}));  // reference: torch.randn (std 1)
  token_ln = register_module("token_ln", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d})));
  token_fc1 = register_module("token_fc1", torch::nn::Linear(k, k));
  token_fc2 = register_module("token_fc2", torch::nn::Linear(k, k));
  channel_ln = register_module("channel_ln", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d})));
  channel_fc1 = register_module("channel_fc1", torch::nn::Linear(d, d));
  channel_fc2 = register_module("channel_fc2", torch::nn::Linear(d, d));
  out_ln = register_module("out_ln", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d})));
  out_fc = register_module("out_fc", torch::nn::Linear(d, d));
  // Reference init of the Mixer linears: trunc_normal(std 0.02) weights, zero bias.
  torch::NoGradGuard ng;
  for (torch::nn::Linear* fc : {&token_fc1, &token_fc2, &channel_fc1, &channel_fc2}) {
    trunc_normal((*fc)->weight, 0.02);
    torch::nn::init::zeros_((*fc)->bias);
  }
}

torch::Tensor GlobalEmbeddingImpl::forward(const torch::Tensor& feats, const Offsets& off) {
  const int64_t d = tokens.size(1), k = tokens.size(0);
  check(feats, off, d, "GlobalEmbedding");
  const double scale = 1.0 / std::sqrt(static_cast<double>(d));
  std::vector<torch::Tensor> per_scan;
  for (std::size_t b = 0; b + 1 < off.size(); ++b) {
    const int64_t n = off[b + 1] - off[b];
    if (n == 0) {  // an empty scan attends to nothing
      per_scan.push_back(torch::zeros({k, d}, feats.options()));
      continue;
    }
    const torch::Tensor f = feats.narrow(0, off[b], n);
    const torch::Tensor a = torch::softmax(tokens.mm(f.t()) * scale, 1);  // [K, n]
    per_scan.push_back(a.mm(f));  // [K, d]
  }
  torch::Tensor z = torch::stack(per_scan);  // [B, K, d]
  // MLP-Mixer: token mixing (across the K tokens) then channel mixing.
  torch::Tensor t = token_ln(z).transpose(1, 2);
  z = z + token_fc2(F::gelu(token_fc1(t))).transpose(1, 2);
  z = z + channel_fc2(F::gelu(channel_fc1(channel_ln(z))));
  z = torch::relu(out_fc(out_ln(z)));
  return z.mean(1);
}

PoseHeadImpl::PoseHeadImpl(int d, int layers, float dropout) {
  trunk = register_module("trunk", torch::nn::Sequential());
  for (int i = 0; i < layers; ++i) {
    trunk->push_back(torch::nn::Linear(d, d));
    trunk->push_back(torch::nn::BatchNorm1d(d));
    trunk->push_back(torch::nn::ReLU());
    trunk->push_back(torch::nn::Dropout(dropout));
  }
  fc_t = register_module("fc_t", torch::nn::Linear(d, 3));
  fc_q = register_module("fc_q", torch::nn::Linear(d, 3));
  t_scale = register_buffer("t_scale", torch::ones({1}));
}

PoseOutput PoseHeadImpl::forward(const torch::Tensor& g) {
  const torch::Tensor h = trunk->size() ? trunk->forward(g) : g;
  return {fc_t(h) * t_scale, fc_q(h)};
}

ProjectionHeadImpl::ProjectionHeadImpl(int d) {
  fc1 = register_module("fc1", torch::nn::Linear(d, d / 2));
  fc2 = register_module("fc2", torch::nn::Linear(d / 2, d / 2));
}

torch::Tensor ProjectionHeadImpl::forward(const torch::Tensor& g) { return fc2(torch::relu(fc1(g))); }

LightLocHeadImpl::LightLocHeadImpl(int d, std::array<int, 2> h, float dropout, int clusters) {
  if (clusters < 1) throw std::invalid_argument("LightLocHead: need at least one cluster");
  mlp = register_module(
      "mlp",
      torch::nn::Sequential(torch::nn::Linear(d, h[0]), torch::nn::BatchNorm1d(h[0]), torch::nn::ReLU(),
                            torch::nn::Dropout(dropout), torch::nn::Linear(h[0], h[1]), torch::nn::BatchNorm1d(h[1]),
                            torch::nn::ReLU(), torch::nn::Dropout(dropout), torch::nn::Linear(h[1], clusters)));
}

torch::Tensor LightLocHeadImpl::forward(const torch::Tensor& feats, const Offsets& off) {
  std::vector<torch::Tensor> pooled;
  for (std::size_t b = 0; b + 1 < off.size(); ++b) {
    const int64_t n = off[b + 1] - off[b];
    pooled.push_back(n ? feats.narrow(0, off[b], n).mean(0) : torch::zeros({feats.size(1)}, feats.options()));
  }
  return mlp->forward(torch::stack(pooled));
}

LfeImpl::LfeImpl(int d, int heads, int mult, float dropout, float beta_) : beta(beta_) {
  ln1 = register_module("ln1", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d})));
  attn = register_module("attn", torch::nn::MultiheadAttention(
                                     torch::nn::MultiheadAttentionOptions(d, heads).dropout(dropout).bias(false)));
  ln2 = register_module("ln2", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d})));
  ffn1 = register_module("ffn1", torch::nn::Linear(d, mult * d));
  ffn2 = register_module("ffn2", torch::nn::Linear(mult * d, d));
  drop = register_module("drop", torch::nn::Dropout(dropout));
  feature_scale = register_buffer("feature_scale", torch::ones({1}));
}

// Multi-head self-attention with the parameters of torch::nn::MultiheadAttention (in_proj_weight
// [3d, d], out_proj.weight [d, d], no biases), written out with mm/bmm: the same math as
// MultiheadAttention's forward, which ran at ~1 GFLOP/s here through its generic path. K and V
// come from all rows; queries go through in row blocks (map_rows: both cores in inference).
torch::Tensor LfeImpl::self_attention(const torch::Tensor& x, const torch::Tensor& rows) {
  const int64_t d = x.size(1), H = attn->options.num_heads(), dh = d / H;
  const torch::Tensor& w = attn->in_proj_weight;
  auto heads = [&](const torch::Tensor& t) { return t.view({t.size(0), H, dh}).transpose(0, 1); };  // [H, L, dh]
  const torch::Tensor kv = map_rows(x, [&](const torch::Tensor& r) { return r.mm(w.narrow(0, d, 2 * d).t()); });
  const torch::Tensor k = heads(kv.narrow(1, 0, d)), v = heads(kv.narrow(1, d, d));
  const double scale = 1.0 / std::sqrt(static_cast<double>(dh));
  return map_rows(rows.defined() ? x.index_select(0, rows) : x, [&](const torch::Tensor& r) {
    const torch::Tensor q = heads(r.mm(w.narrow(0, 0, d).t())) * scale;
    torch::Tensor a = torch::softmax(torch::bmm(q, k.transpose(1, 2)), -1);  // [H, Lr, L]
    a = F::dropout(a, F::DropoutFuncOptions().p(attn->options.dropout()).training(is_training()));
    return attn->out_proj->forward(torch::bmm(a, v).transpose(0, 1).reshape({r.size(0), d}));
  });
}

namespace {
// `rows` of LfeImpl::forward / SceneModelImpl::local: one index tensor per scan, each inside its
// scan; checked where they arrive (CPU in practice), then moved to the features' device.
std::vector<torch::Tensor> checked_rows(const std::vector<torch::Tensor>& rows, const Offsets& off,
                                        torch::Device device, const char* who) {
  if (rows.empty()) return {};
  if (rows.size() + 1 != off.size())
    throw std::invalid_argument(std::string(who) + ": one row-index tensor per scan expected");
  std::vector<torch::Tensor> out;
  for (std::size_t b = 0; b < rows.size(); ++b) {
    const torch::Tensor r = rows[b].to(torch::kInt64);
    if (r.numel() > 0 && (r.min().item<int64_t>() < 0 || r.max().item<int64_t>() >= off[b + 1] - off[b]))
      throw std::invalid_argument(std::string(who) + ": a row index lies outside its scan");
    out.push_back(r.to(device));
  }
  return out;
}
}  // namespace

torch::Tensor LfeImpl::forward(const torch::Tensor& feats, const Offsets& off,
                               const std::vector<torch::Tensor>& rows_in) {
  check(feats, off, ln1->options.normalized_shape()[0], "Lfe");
  const std::vector<torch::Tensor> rows = checked_rows(rows_in, off, feats.device(), "Lfe");
  std::vector<torch::Tensor> out;
  for (std::size_t b = 0; b + 1 < off.size(); ++b) {
    const int64_t n = off[b + 1] - off[b];
    const torch::Tensor sel = rows.empty() ? torch::Tensor() : rows[b];
    if (n == 0 || (sel.defined() && sel.numel() == 0)) continue;
    const torch::Tensor f = feats.narrow(0, off[b], n);
    const torch::Tensor fq = sel.defined() ? f.index_select(0, sel) : f;
    torch::Tensor x = fq + drop(self_attention(ln1(f), sel));
    x = map_rows(x, [this](const torch::Tensor& r) { return r + drop(ffn2(F::gelu(ffn1(ln2(r))))); });
    out.push_back(fq + (beta * feature_scale) * F::normalize(x, F::NormalizeFuncOptions().dim(1)));
  }
  if (out.empty()) return rows.empty() ? feats.clone() : feats.narrow(0, 0, 0).clone();
  return torch::cat(out, 0);
}

RegressorImpl::RegressorImpl(int in, int c, int n_blocks, const std::string& block_form) {
  if (in != c) input = register_module("input", torch::nn::Linear(in, c));
  blocks = register_module("blocks", torch::nn::ModuleList());
  for (int i = 0; i < n_blocks; ++i) blocks->push_back(ResBlock(c, block_form == "reference"));
  head1 = register_module("head1", torch::nn::Linear(c, c));
  head2 = register_module("head2", torch::nn::Linear(c, 2 * c));
  head3 = register_module("head3", torch::nn::Linear(2 * c, 3));
  out_scale = register_buffer("out_scale", torch::ones({1}));
}

torch::Tensor RegressorImpl::forward(const torch::Tensor& x_in) {
  return map_rows(x_in, [this](const torch::Tensor& r) {  // a per-cell MLP: row blocks in parallel
    torch::Tensor x = input ? torch::relu(input(r)) : r;
    for (const auto& m : *blocks) x = m->as<ResBlockImpl>()->forward(x);
    return head3(torch::relu(head2(torch::relu(head1(x))))) * out_scale;
  });
}

torch::Tensor regressor_input(const torch::Tensor& global, const torch::Tensor& local, const Offsets& off,
                              double noise_std, const torch::Tensor& cell_xyz, double gain) {
  if (global.dim() != 2 || global.size(0) + 1 != static_cast<int64_t>(off.size()))
    throw std::invalid_argument("regressor_input: one global row per scan expected");
  torch::Tensor g = F::normalize(global, F::NormalizeFuncOptions().dim(1));
  if (noise_std > 0) g = g + torch::randn_like(g) * noise_std;
  if (gain != 1.0) g = g * gain;
  const torch::Tensor rep = torch::repeat_interleave(g, counts_of(off, g.device()), 0);
  return cell_xyz.defined() ? torch::cat({rep, local, cell_xyz}, 1) : torch::cat({rep, local}, 1);
}

torch::Tensor barlow_twins_loss(const torch::Tensor& z1, const torch::Tensor& z2, double lambda) {
  if (z1.sizes() != z2.sizes() || z1.dim() != 2 || z1.size(0) < 2)
    throw std::invalid_argument("barlow_twins_loss: two [B >= 2, D] views of the same shape");
  auto standardise = [](const torch::Tensor& z) {
    const torch::Tensor mu = z.mean(0, true);
    const torch::Tensor var = z.var(0, /*unbiased=*/false, true);
    return (z - mu) / torch::sqrt(var + 1e-5);  // BatchNorm1d(affine=false), training statistics
  };
  const torch::Tensor c = standardise(z1).t().mm(standardise(z2)) / static_cast<double>(z1.size(0));
  const torch::Tensor diag = torch::diagonal(c);
  const torch::Tensor on = (diag - 1).pow(2).sum();
  const torch::Tensor off = c.pow(2).sum() - diag.pow(2).sum();
  return on + lambda * off;
}

torch::Tensor pose_loss(const PoseOutput& pred, const torch::Tensor& t, const torch::Tensor& logq, double beta) {
  return F::l1_loss(pred.t, t) + beta * F::l1_loss(pred.logq, logq);
}

torch::Tensor rotation_from_logq(const torch::Tensor& logq) {
  const torch::Tensor n = logq.norm(2, 1, true).clamp_min(1e-12);
  const torch::Tensor w = torch::cos(n).squeeze(1), v = logq * (torch::sin(n) / n);
  const torch::Tensor x = v.select(1, 0), y = v.select(1, 1), z = v.select(1, 2);
  return torch::stack({1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y), 2 * (x * y + w * z),
                       1 - 2 * (x * x + z * z), 2 * (y * z - w * x), 2 * (x * z - w * y), 2 * (y * z + w * x),
                       1 - 2 * (x * x + y * y)},
                      1)
      .view({-1, 3, 3});
}

torch::Tensor rotation_angle_deg(const torch::Tensor& logq_a, const torch::Tensor& logq_b) {
  const torch::Tensor rel = torch::bmm(rotation_from_logq(logq_a).transpose(1, 2), rotation_from_logq(logq_b));
  const torch::Tensor cos = ((rel.diagonal(0, 1, 2).sum(1) - 1) / 2).clamp(-1.0, 1.0);
  return torch::acos(cos) * (180.0 / M_PI);
}

torch::Tensor lightloc_loss(const torch::Tensor& logits, const torch::Tensor& labels, double smoothing) {
  return F::cross_entropy(logits, labels, F::CrossEntropyFuncOptions().label_smoothing(smoothing));
}

SceneModelImpl::SceneModelImpl(const Profile& p, const std::string& head, bool lfe_on, int clusters)
    : profile(p), global_head(head), use_lfe(lfe_on), num_clusters(clusters) {
  const std::string err = p.validate();
  if (!err.empty()) throw std::invalid_argument("SceneModel: profile: " + err);
  int g_dim = p.d;
  if (head == "reloc") {
    // Not "global": a Python keyword, which the TorchScript archive of a checkpoint cannot parse.
    global = register_module("global_embedding", GlobalEmbedding(p.d, p.tokens));
    pose = register_module("pose", PoseHead(p.d, p.pose_layers, p.pose_dropout));
    proj = register_module("proj", ProjectionHead(p.d));
  } else if (head == "lightloc") {
    lightloc = register_module("lightloc", LightLocHead(p.d, p.lightloc_hidden, p.lightloc_dropout, clusters));
    g_dim = clusters;
  } else {
    throw std::invalid_argument("SceneModel: global head must be 'reloc' or 'lightloc', got '" + head + "'");
  }
  if (use_lfe) lfe = register_module("lfe", Lfe(p.d, p.lfe_heads, p.lfe_ffn_mult, p.lfe_dropout, p.lfe_beta));
  const int in = g_dim + p.d + (p.cell_xyz ? 3 : 0);
  regressor = register_module(
      "regressor", Regressor(in, p.regressor_width > 0 ? p.regressor_width : in, p.regressor_blocks, p.block_form));
  if (p.coord_prior == "pose_head") {
    if (!pose) throw std::invalid_argument("SceneModel: coord_prior 'pose_head' needs the ReLoc global head");
    xyz_scale = register_buffer("xyz_scale", torch::ones({1}));
  }
}

torch::Tensor SceneModelImpl::descriptor(const torch::Tensor& feats, const Offsets& off) {
  return global ? global->forward(feats, off) : lightloc->forward(feats, off);
}

torch::Tensor SceneModelImpl::local(const torch::Tensor& feats, const Offsets& off,
                                    const std::vector<torch::Tensor>& rows) {
  if (lfe) return lfe->forward(feats, off, rows);
  if (rows.empty()) return feats;
  std::vector<torch::Tensor> global_rows = checked_rows(rows, off, feats.device(), "local");
  for (std::size_t b = 0; b < global_rows.size(); ++b) global_rows[b] = global_rows[b] + off[b];
  return feats.index_select(0, torch::cat(global_rows));
}

torch::Tensor SceneModelImpl::regress(const torch::Tensor& global, const torch::Tensor& local_feats, const Offsets& off,
                                      const torch::Tensor& cell_xyz, double noise_std) {
  torch::Tensor xyz;
  if (profile.cell_xyz) {
    if (!cell_xyz.defined() || cell_xyz.dim() != 2 || cell_xyz.size(1) != 3 || cell_xyz.size(0) != local_feats.size(0))
      throw std::invalid_argument("SceneModel: profile has cell_xyz: one LiDAR point [N, 3] per cell is required");
    xyz = cell_xyz / (xyz_scale.defined() ? xyz_scale : regressor->out_scale);  // the labels' unit
  }
  const torch::Tensor out =
      regressor->forward(regressor_input(global, local_feats, off, noise_std, xyz, profile.global_gain));
  const torch::Tensor prior = coord_prior(global, off, cell_xyz);
  return prior.defined() ? out + prior : out;
}

torch::Tensor SceneModelImpl::coord_prior(const torch::Tensor& global, const Offsets& off,
                                          const torch::Tensor& cell_xyz) {
  if (profile.coord_prior != "pose_head") return {};
  torch::NoGradGuard no_grad;
  const PoseOutput p = pose->forward(global);  // t [B, 3] mean-centred, logq [B, 3]
  const torch::Tensor R = rotation_from_logq(p.logq);
  const torch::Tensor counts = counts_of(off, global.device());
  const torch::Tensor R_cells = torch::repeat_interleave(R, counts, 0);  // [N, 3, 3]
  const torch::Tensor t_cells = torch::repeat_interleave(p.t, counts, 0);
  return torch::bmm(R_cells, cell_xyz.unsqueeze(2)).squeeze(2) + t_cells;
}

torch::Tensor SceneModelImpl::forward(const torch::Tensor& feats, const Offsets& off, const torch::Tensor& cell_xyz,
                                      double noise_std) {
  return regress(descriptor(feats, off), local(feats, off), off, cell_xyz, noise_std);
}

}  // namespace reloc::models
