#pragma once
// Sparse tensors on integer voxel coordinates and sparse 3D convolutions (MinkowskiEngine
// semantics, as in LightLoc/ReLoc), implemented as gather -> matmul -> scatter-add so autograd works
// and the same code runs on CPU and CUDA. Kernel maps are built on the CPU with an open-addressing
// hash (OpenMP) and cached per scan batch and per stride in a CoordContext.
//
// Coordinates: int32 [N, 4] rows (batch, x, y, z) on the CPU, in units of the tensor's stride grid
// (stride-s coordinate = floor(stride-1 coordinate / s)), unique and sorted lexicographically, so
// for one scan the stride-8 rows are in the same order as reloc::pool_to_stride(coords, 8).coords.
#include <torch/torch.h>

#include <map>
#include <memory>
#include <mutex>
#include <tuple>
#include <vector>

#include "reloc/core/voxelize.hpp"

namespace reloc::models {

// Input/output index pairs of one convolution, grouped by kernel offset. Within one offset every
// output appears at most once (and every input at most once), so scatter-add has no conflicts.
struct KernelMap {
  int in_stride = 1, out_stride = 1, ksize = 1;
  int64_t num_in = 0, num_out = 0;
  // Offset k of a k3 kernel is (dx, dy, dz) = (k / 9 - 1, k / 3 % 3 - 1, k % 3 - 1).
  std::vector<std::vector<int64_t>> in_cpu, out_cpu;  // per offset, sorted by output index
  std::vector<torch::Tensor> in_idx, out_idx;  // same, int64 on the context's device
  int64_t total_pairs = 0;
  bool identity_center = false;  // submanifold: offset 13 is in == out for every row (no gather)
};

// Coordinates of one batch of scans at every stride plus the cached kernel maps. Not copyable;
// shared by all SparseTensors of one forward pass. Thread-safe (the cache is under a mutex).
class CoordContext {
 public:
  // coords1: int32 [N, 4] CPU, unique, sorted; batch ids 0..B-1 contiguous. Throws
  // std::invalid_argument on unsorted/duplicate rows or coordinates out of the hashable range.
  CoordContext(torch::Tensor coords1, int64_t batch_size, torch::Device device);
  const torch::Tensor& coords(int stride);  // int32 [N_s, 4] CPU (computed lazily)
  std::vector<int64_t> batch_offsets(int stride);  // B + 1 row offsets per scan
  // ksize 1 or 3; out_stride == in_stride (submanifold) or 2 * in_stride (strided).
  const KernelMap& kernel_map(int in_stride, int out_stride, int ksize);
  torch::Device device() const { return device_; }
  int64_t batch_size() const { return batch_size_; }

 private:
  std::mutex mu_;
  std::map<int, torch::Tensor> coords_;
  std::map<std::tuple<int, int, int>, std::unique_ptr<KernelMap>> maps_;
  int64_t batch_size_;
  torch::Device device_;
};

struct SparseTensor {
  torch::Tensor feats;  // float [N, C] on ctx->device()
  int stride = 1;
  std::shared_ptr<CoordContext> ctx;

  int64_t size() const { return feats.size(0); }
  const torch::Tensor& coords() const { return ctx->coords(stride); }
  std::vector<int64_t> offsets() const { return ctx->batch_offsets(stride); }
  SparseTensor with(torch::Tensor f) const { return {std::move(f), stride, ctx}; }
};

// One sparse tensor for a batch of voxelized scans (one VoxelGrid each, sorted as voxelize returns
// them): coords get the scan's batch index, features = the voxel's mean point (metres, LiDAR frame).
SparseTensor make_input(const std::vector<const VoxelGrid*>& scans, torch::Device device);
// Same with arbitrary per-voxel features (rows in the scans' voxel order, concatenated).
SparseTensor make_sparse(const std::vector<const std::vector<Eigen::Vector3i>*>& scans, torch::Tensor feats);

// Brute-force kernel map (O(N_in * N_out)) for tests.
KernelMap brute_force_kernel_map(const torch::Tensor& in_coords, const torch::Tensor& out_coords, int ksize,
                                 bool strided);

// out[o] = bias + sum_k sum_{(i,o) in map_k} feats[i] W[k]; weight [K, Cin, Cout]. Autograd path:
// index_select -> mm -> index_add_ (any device).
torch::Tensor sparse_conv(const torch::Tensor& feats, const KernelMap& km, const torch::Tensor& weight,
                          const torch::Tensor& bias);
// Inference-only CPU kernel (no autograd): OpenMP gather -> one GEMM per offset -> conflict-free
// scatter-add, same accumulation order as sparse_conv. Tested equal to it.
torch::Tensor sparse_conv_fused(const torch::Tensor& feats, const KernelMap& km, const torch::Tensor& weight,
                                const torch::Tensor& bias);

// Sparse 3D convolution, kernel 1 or 3, stride 1 (submanifold) or 2. Weight [K, Cin, Cout], Kaiming
// init. Uses the fused kernel when grad mode is off and the features are on the CPU (set fused=false
// to force the autograd path).
class SparseConv3dImpl : public torch::nn::Module {
 public:
  SparseConv3dImpl(int cin, int cout, int ksize, int stride);
  SparseTensor forward(const SparseTensor& x);
  int64_t flops(const KernelMap& km) const;  // 2 * pairs * Cin * Cout
  int cin, cout, ksize, stride;
  bool fused = true;
  torch::Tensor weight, bias;
};
TORCH_MODULE(SparseConv3d);

}  // namespace reloc::models
