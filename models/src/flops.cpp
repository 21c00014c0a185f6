#include "reloc/models/networks.hpp"

namespace reloc::models {

FlopReport count_flops(Backbone& bb, SceneModelImpl& scene, const SparseTensor& x) {
  FlopReport r;
  r.voxels = x.size();
  int stride = 1;
  for (auto& [name, c] : bb->convs()) {
    const KernelMap& km = x.ctx->kernel_map(stride, stride * c->stride, c->ksize);
    r.convs.emplace_back(name, c->flops(km));
    r.backbone += c->flops(km);
    stride *= c->stride;
  }
  const Profile& p = scene.profile;
  const int64_t M = x.ctx->coords(8).size(0), d = p.d, K = p.tokens;
  r.cells = M;
  int64_t g_dim = d;
  if (scene.global) {
    r.global = 2 * (2 * K * M * d)  // token-voxel scores + weighted sum
               + 2 * (2 * K * K * d)  // token mixing
               + 2 * (2 * K * d * d)  // channel mixing
               + 2 * K * d * d;  // Linear + ReLU
  } else {
    const int64_t h0 = p.lightloc_hidden[0], h1 = p.lightloc_hidden[1];
    g_dim = scene.num_clusters;
    r.global = 2 * (d * h0 + h0 * h1 + h1 * g_dim);
  }
  if (scene.lfe)
    r.lfe = 2 * 4 * M * d * d  // Q, K, V, output projections
            + 2 * 2 * M * M * d  // QK^T and AV
            + 2 * 2 * M * d * p.lfe_ffn_mult * d;  // FFN
  const int64_t in = g_dim + d + (p.cell_xyz ? 3 : 0), c = p.regressor_width > 0 ? p.regressor_width : in;
  int64_t per_row = (in != c ? in * c : 0) + p.regressor_blocks * (c * c + 4 * c * c) + c * c + 2 * c * c + 2 * c * 3;
  r.regressor = 2 * M * per_row;
  return r;
}

}  // namespace reloc::models
