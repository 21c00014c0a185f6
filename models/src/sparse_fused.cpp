// Inference-only CPU sparse convolution. Same arithmetic as sparse_conv (gather, one GEMM per kernel
// offset, scatter-add in offset order), but gather/scatter run in parallel with OpenMP into reused
// buffers instead of allocating through index_select/index_add. Within one offset each output row
// receives at most one product row, so the scatter needs no atomics.
#include <cstring>
#include <stdexcept>

#include "reloc/models/sparse.hpp"

namespace reloc::models {

torch::Tensor sparse_conv_fused(const torch::Tensor& feats_in, const KernelMap& km,
                                const torch::Tensor& weight, const torch::Tensor& bias) {
  if (!feats_in.device().is_cpu() || feats_in.scalar_type() != torch::kFloat32)
    throw std::invalid_argument("sparse_conv_fused: CPU float32 features only");
  torch::NoGradGuard no_grad;
  const torch::Tensor feats = feats_in.contiguous();
  const int K = static_cast<int>(km.in_cpu.size());
  const int c = K / 2;
  const int64_t cin = feats.size(1), cout = weight.size(2);
  torch::Tensor out;
  if (km.identity_center)
    out = torch::addmm(bias, feats, weight[c]);
  else
    out = bias.unsqueeze(0).repeat({km.num_out, 1});
  int64_t max_pairs = 0;
  for (int k = 0; k < K; ++k) max_pairs = std::max<int64_t>(max_pairs, km.in_cpu[k].size());
  torch::Tensor gathered = torch::empty({max_pairs, cin});
  torch::Tensor prod = torch::empty({max_pairs, cout});
  const float* src = feats.data_ptr<float>();
  float* dst = out.data_ptr<float>();
  for (int k = 0; k < K; ++k) {
    const int64_t n = static_cast<int64_t>(km.in_cpu[k].size());
    if ((km.identity_center && k == c) || n == 0) continue;
    const int64_t* ii = km.in_cpu[k].data();
    const int64_t* oo = km.out_cpu[k].data();
    float* g = gathered.data_ptr<float>();
#pragma omp parallel for schedule(static)
    for (int64_t r = 0; r < n; ++r)
      std::memcpy(g + r * cin, src + ii[r] * cin, sizeof(float) * static_cast<std::size_t>(cin));
    torch::Tensor p = prod.narrow(0, 0, n);
    torch::mm_out(p, gathered.narrow(0, 0, n), weight[k]);
    const float* pp = p.data_ptr<float>();
#pragma omp parallel for schedule(static)
    for (int64_t r = 0; r < n; ++r) {
      float* o = dst + oo[r] * cout;
      const float* q = pp + r * cout;
      for (int64_t j = 0; j < cout; ++j) o[j] += q[j];
    }
  }
  return out;
}

}  // namespace reloc::models
