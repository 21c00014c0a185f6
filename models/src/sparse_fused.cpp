// Inference-only CPU sparse convolution. Same arithmetic as sparse_conv (gather, one GEMM per kernel
// offset, scatter-add in offset order), without autograd's allocations:
//   1. the offsets' gather + GEMM run in parallel, one offset per thread at a time (OpenBLAS runs
//      single-threaded beside torch's OpenMP threads, so this is what puts both cores on the GEMMs);
//   2. the scatter-add then runs offset by offset, rows in parallel. Within one offset each output
//      row receives at most one product row (no atomics), and the offsets are summed in the same
//      order as sparse_conv, so the result is bit-identical to it.
#include <cstring>
#include <stdexcept>

#include "reloc/models/sparse.hpp"

namespace reloc::models {

torch::Tensor sparse_conv_fused(const torch::Tensor& feats_in, const KernelMap& km, const torch::Tensor& weight,
                                const torch::Tensor& bias) {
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
  // Products of every offset, back to back: row offset of offset k in `prod` is start[k].
  std::vector<int64_t> start(K + 1, 0);
  std::vector<int> work;
  int64_t max_pairs = 0;
  for (int k = 0; k < K; ++k) {
    const int64_t n = static_cast<int64_t>(km.in_cpu[k].size());
    const bool skip = (km.identity_center && k == c) || n == 0;
    start[k + 1] = start[k] + (skip ? 0 : n);
    if (!skip) work.push_back(k);
    max_pairs = std::max(max_pairs, n);
  }
  if (work.empty()) return out;
  torch::Tensor prod = torch::empty({start[K], cout});
  const torch::Tensor w = weight.detach().contiguous();
  const float* src = feats.data_ptr<float>();
  const int nwork = static_cast<int>(work.size());
  const bool inference = c10::InferenceMode::is_enabled();
#pragma omp parallel
  {
    // Autograd and inference modes are per thread: the workers take the caller's.
    c10::InferenceMode worker_inference(inference);
    torch::NoGradGuard worker_no_grad;
    torch::Tensor gathered = torch::empty({max_pairs, cin});  // per thread
    float* g = gathered.data_ptr<float>();
#pragma omp for schedule(dynamic, 1)
    for (int t = 0; t < nwork; ++t) {
      const int k = work[t];
      const int64_t n = start[k + 1] - start[k];
      const int64_t* ii = km.in_cpu[k].data();
      for (int64_t r = 0; r < n; ++r)
        std::memcpy(g + r * cin, src + ii[r] * cin, sizeof(float) * static_cast<std::size_t>(cin));
      torch::Tensor p = prod.narrow(0, start[k], n);
      torch::mm_out(p, gathered.narrow(0, 0, n), w[k]);
    }
  }
  float* dst = out.data_ptr<float>();
  const float* pp = prod.data_ptr<float>();
  for (const int k : work) {
    const int64_t n = start[k + 1] - start[k];
    const int64_t* oo = km.out_cpu[k].data();
    const float* base = pp + start[k] * cout;
#pragma omp parallel for schedule(static)
    for (int64_t r = 0; r < n; ++r) {
      float* o = dst + oo[r] * cout;
      const float* q = base + r * cout;
      for (int64_t j = 0; j < cout; ++j) o[j] += q[j];
    }
  }
  return out;
}

}  // namespace reloc::models
