#pragma once
// The networks of DESIGN.md section 3, sized by a Profile. Per-scan operations take the batch's row
// offsets (SparseTensor::offsets(), B + 1 entries) so one call handles several scans of different
// sizes. All modules run on CPU or CUDA (device of their inputs).
#include <torch/torch.h>

#include <string>
#include <vector>

#include "reloc/models/profile.hpp"
#include "reloc/models/sparse.hpp"

namespace reloc::models {

using Offsets = std::vector<int64_t>;  // B + 1 row offsets into [N, C] features

// conv1 3->s0 k3 s1; conv2 s0->s1 k3 s2; conv3 s1->s2 k3 s2; conv4 s2->s3 k3 s2 (stride 8);
// res1: s3->s3 k3, k1, k3 + identity; res2: s3->d k3, d->d k1, d->d k3 + 1x1 skip. Bias + ReLU, no
// norm; residual joins per Profile::block_form. Input: a stride-1 SparseTensor with 3 features (voxel xyz). Output: stride-8, d features.
class BackboneImpl : public torch::nn::Module {
 public:
  explicit BackboneImpl(const Profile& p);
  SparseTensor forward(const SparseTensor& x);
  // Set the autograd/fused choice of every conv (fused is used only without grad on CPU anyway).
  void set_fused(bool on);
  // FLOPs of one forward over the batch behind `x` (kernel maps are built and cached).
  int64_t flops(const SparseTensor& x);
  std::vector<std::pair<std::string, SparseConv3d>> convs();  // in execution order
  SparseConv3d conv1{nullptr}, conv2{nullptr}, conv3{nullptr}, conv4{nullptr};
  SparseConv3d res1a{nullptr}, res1b{nullptr}, res1c{nullptr};
  SparseConv3d res2a{nullptr}, res2b{nullptr}, res2c{nullptr}, res2skip{nullptr};
  std::string block_form;  // Profile::block_form
};
TORCH_MODULE(Backbone);

// K learnable tokens attend (single head, scaled dot product, no projections) over one scan's
// voxel features; one MLP-Mixer layer (token + channel mixing); LN; Linear d->d + ReLU; mean over
// tokens. Returns [B, d].
class GlobalEmbeddingImpl : public torch::nn::Module {
 public:
  GlobalEmbeddingImpl(int d, int tokens);
  torch::Tensor forward(const torch::Tensor& feats, const Offsets& offsets);
  torch::Tensor tokens;
  torch::nn::LayerNorm token_ln{nullptr}, channel_ln{nullptr}, out_ln{nullptr};
  torch::nn::Linear token_fc1{nullptr}, token_fc2{nullptr}, channel_fc1{nullptr}, channel_fc2{nullptr}, out_fc{nullptr};
};
TORCH_MODULE(GlobalEmbedding);

struct PoseOutput {
  torch::Tensor t, logq;  // [B, 3] each (mean-centred translation, log-quaternion)
};

// layers x [Linear d, BatchNorm1d, ReLU, Dropout p], then Linear -> t (3) and Linear -> logq (3).
class PoseHeadImpl : public torch::nn::Module {
 public:
  PoseHeadImpl(int d, int layers, float dropout);
  PoseOutput forward(const torch::Tensor& g);
  torch::nn::Sequential trunk{nullptr};
  torch::nn::Linear fc_t{nullptr}, fc_q{nullptr};
  // [1] buffer, metres per unit of fc_t (the scene's position spread, set by the trainer): AdamW
  // moves weights by ~lr per step, so unit-scale outputs learn a 50 m scene in tens of steps.
  torch::Tensor t_scale;
};
TORCH_MODULE(PoseHead);

// d -> d/2, ReLU, d/2 -> d/2 (input of the Barlow Twins loss).
class ProjectionHeadImpl : public torch::nn::Module {
 public:
  explicit ProjectionHeadImpl(int d);
  torch::Tensor forward(const torch::Tensor& g);
  torch::nn::Linear fc1{nullptr}, fc2{nullptr};
};
TORCH_MODULE(ProjectionHead);

// LightLoc baseline: GAP over each scan -> h0 BN ReLU Drop -> h1 BN ReLU Drop -> C logits [B, C].
class LightLocHeadImpl : public torch::nn::Module {
 public:
  LightLocHeadImpl(int d, std::array<int, 2> hidden, float dropout, int clusters);
  torch::Tensor forward(const torch::Tensor& feats, const Offsets& offsets);
  torch::nn::Sequential mlp{nullptr};
};
TORCH_MODULE(LightLocHead);

// Local feature enhancement: f_E = pre-norm [LN -> MHSA (heads, no QKV bias, dropout) -> +res;
// LN -> FFN d->mult*d GELU ->d -> +res]; returns F + beta * feature_scale * normalize(f_E(F)), per
// scan. [N, d].
// `rows` (optional, one int64 tensor per scan, indices local to that scan) asks for those output
// rows only, concatenated scan by scan: keys and values still come from every cell, so the rows are
// exactly those of the full output, at the cost of the rows asked for (stage 2 trains on 256
// sampled cells per scan, about a sixth of them).
class LfeImpl : public torch::nn::Module {
 public:
  LfeImpl(int d, int heads, int ffn_mult, float dropout, float beta);
  torch::Tensor forward(const torch::Tensor& feats, const Offsets& offsets,
                        const std::vector<torch::Tensor>& rows = {});
  // [L, d] -> [L, d] (or [R, d] for the query rows `rows` of x), one scan.
  torch::Tensor self_attention(const torch::Tensor& x, const torch::Tensor& rows = {});
  torch::nn::LayerNorm ln1{nullptr}, ln2{nullptr};
  torch::nn::MultiheadAttention attn{nullptr};
  torch::nn::Linear ffn1{nullptr}, ffn2{nullptr};
  torch::nn::Dropout drop{nullptr};
  float beta;
  // [1] buffer: the RMS norm of the backbone's local features (set by stage 2). The enhancement
  // is added as F + beta * feature_scale * normalize(f_E(F)), so beta is relative to |F| as in the
  // paper (whose features are ~unit); without it a 0.1 step on |F| >> 1 did nothing.
  torch::Tensor feature_scale;
};
TORCH_MODULE(Lfe);

// [M, in] -> [M, 3]: optional in->c Linear+ReLU (when in != c), `blocks` residual blocks
// (c->c, c->2c, 2c->c + skip, joined per Profile::block_form), then c->c, c->2c, 2c->3 (ReLU between). Output: world xyz
// relative to the scene's coordinate mean.
class RegressorImpl : public torch::nn::Module {
 public:
  RegressorImpl(int in, int c, int blocks, const std::string& block_form = "reference");
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Linear input{nullptr};
  torch::nn::ModuleList blocks{nullptr};
  torch::nn::Linear head1{nullptr}, head2{nullptr}, head3{nullptr};
  torch::Tensor out_scale;  // [1] buffer, metres per output unit (the labels' spread; see PoseHead)
};
TORCH_MODULE(Regressor);

// [gain * (normalize(global) (+ N(0, noise_std) if noise_std > 0)), local (, cell_xyz if
// defined)] per voxel: [N, G + d (+ 3)].
torch::Tensor regressor_input(const torch::Tensor& global, const torch::Tensor& local, const Offsets& offsets,
                              double noise_std = 0.0, const torch::Tensor& cell_xyz = {}, double gain = 1.0);

// Barlow Twins on two [B, D] views: z standardised over the batch (BatchNorm without affine, biased
// variance), C = z1^T z2 / B, loss = sum_i (1 - C_ii)^2 + lambda * sum_{i != j} C_ij^2.
torch::Tensor barlow_twins_loss(const torch::Tensor& z1, const torch::Tensor& z2, double lambda = 5e-3);
// L1(t) + beta * L1(logq), mean reduction; targets mean-centred.
torch::Tensor pose_loss(const PoseOutput& pred, const torch::Tensor& t, const torch::Tensor& logq, double beta = 100.0);
// Rotation matrices [B, 3, 3] of log-quaternions [B, 3] (q = (cos |v|, sin |v| v / |v|), as
// reloc::log_to_quat), and the angle between two batches of them (degrees, [B]).
torch::Tensor rotation_from_logq(const torch::Tensor& logq);
torch::Tensor rotation_angle_deg(const torch::Tensor& logq_a, const torch::Tensor& logq_b);
// Cross-entropy with label smoothing (labels int64 [B]).
torch::Tensor lightloc_loss(const torch::Tensor& logits, const torch::Tensor& labels, double smoothing = 0.1);

// Everything a scene bundle holds. global_head "reloc": global + pose + proj heads; "lightloc":
// the LightLoc classifier (its L2-normalised logits are the descriptor). lfe may be off.
class SceneModelImpl : public torch::nn::Module {
 public:
  SceneModelImpl(const Profile& p, const std::string& global_head, bool use_lfe, int num_clusters);
  // Descriptor per scan [B, G] (G = d or C), before normalisation.
  torch::Tensor descriptor(const torch::Tensor& feats, const Offsets& offsets);
  // Local features after LFE (identity when lfe is off); `rows` as in LfeImpl::forward.
  torch::Tensor local(const torch::Tensor& feats, const Offsets& offsets, const std::vector<torch::Tensor>& rows = {});
  // Regressor on a descriptor per scan and local features per cell; `cell_xyz` [N, 3] (each
  // cell's mean LiDAR-frame point) is required when profile.cell_xyz, ignored otherwise.
  torch::Tensor regress(const torch::Tensor& global, const torch::Tensor& local, const Offsets& offsets,
                        const torch::Tensor& cell_xyz, double noise_std = 0.0);
  // Profile coord_prior "pose_head": T * cell_xyz per cell [N, 3] from the pose head's pose per scan
  // (no gradient: the head is stage 1's, frozen); undefined for "none".
  torch::Tensor coord_prior(const torch::Tensor& global, const Offsets& offsets, const torch::Tensor& cell_xyz);
  // Full stage-2 path: scene coordinates (relative to the coordinate mean) per voxel [N, 3].
  torch::Tensor forward(const torch::Tensor& feats, const Offsets& offsets, const torch::Tensor& cell_xyz,
                        double noise_std = 0.0);
  Profile profile;
  std::string global_head;
  bool use_lfe;
  int num_clusters;
  GlobalEmbedding global{nullptr};
  PoseHead pose{nullptr};
  ProjectionHead proj{nullptr};
  LightLocHead lightloc{nullptr};
  Lfe lfe{nullptr};
  Regressor regressor{nullptr};
  // coord_prior "pose_head" only: the unit of the regressor's cell_xyz input (the output's unit
  // without a prior: the labels' RMS), since out_scale is then the offsets' RMS.
  torch::Tensor xyz_scale;
};
TORCH_MODULE(SceneModel);

int64_t count_parameters(torch::nn::Module& m);

// Multiply-adds x 2 of one inference pass over the batch behind `x` (batch 1 intended): backbone per
// conv from the actual kernel maps (pairs * Cin * Cout * 2), heads analytically from the stride-8
// cell count M (LFE includes the M^2 attention terms). Training-only heads (pose, projection) are
// excluded.
struct FlopReport {
  int64_t voxels = 0, cells = 0;
  std::vector<std::pair<std::string, int64_t>> convs;
  int64_t backbone = 0, global = 0, lfe = 0, regressor = 0;
  int64_t total() const { return backbone + global + lfe + regressor; }
};
FlopReport count_flops(Backbone& bb, SceneModelImpl& scene, const SparseTensor& x);

}  // namespace reloc::models
