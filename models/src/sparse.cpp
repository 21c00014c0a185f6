#include "reloc/models/sparse.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>
#ifdef _OPENMP
#include <omp.h>
#else
inline int omp_get_num_threads() { return 1; }
inline int omp_get_thread_num() { return 0; }
#endif

namespace reloc::models {

namespace {

// (batch, x, y, z) -> 64-bit key, monotone in lexicographic order: 10 bits batch, 18 bits per axis
// (+-131072 voxels = +-32 km at 0.25 m).
constexpr int64_t kAxisBias = 1 << 17;
constexpr int64_t kMaxBatch = 1022;  // keeps the all-ones key free as the empty-slot sentinel
constexpr uint64_t kEmpty = ~uint64_t{0};

inline bool in_range(int32_t v) { return v >= -kAxisBias && v < kAxisBias - 1; }
inline uint64_t pack(int64_t b, int64_t x, int64_t y, int64_t z) {
  return (uint64_t(b) << 54) | (uint64_t(x + kAxisBias) << 36) | (uint64_t(y + kAxisBias) << 18) |
         uint64_t(z + kAxisBias);
}
inline int32_t floordiv2(int32_t v) { return v >= 0 ? v / 2 : -((-v + 1) / 2); }

// Open-addressing (linear probing) map key -> row; built once, then queried from many threads.
// Key and row sit side by side, so a probe touches one cache line.
class CoordHash {
 public:
  explicit CoordHash(const torch::Tensor& coords) {
    const int64_t n = coords.size(0);
    std::size_t cap = 16;
    while (cap < static_cast<std::size_t>(2 * n + 1)) cap <<= 1;
    mask_ = cap - 1;
    slots_.assign(cap, Slot{kEmpty, -1});
    const int32_t* c = coords.data_ptr<int32_t>();
    for (int64_t i = 0; i < n; ++i) {
      const uint64_t k = pack(c[4 * i], c[4 * i + 1], c[4 * i + 2], c[4 * i + 3]);
      std::size_t s = slot(k);
      while (slots_[s].key != kEmpty) s = (s + 1) & mask_;
      slots_[s] = Slot{k, i};
    }
  }
  int64_t find(int64_t b, int64_t x, int64_t y, int64_t z) const {
    if (x < -kAxisBias || x >= kAxisBias || y < -kAxisBias || y >= kAxisBias || z < -kAxisBias || z >= kAxisBias)
      return -1;
    const uint64_t k = pack(b, x, y, z);
    for (std::size_t s = slot(k);; s = (s + 1) & mask_) {
      if (slots_[s].key == k) return slots_[s].row;
      if (slots_[s].key == kEmpty) return -1;
    }
  }

 private:
  struct Slot {
    uint64_t key;
    int64_t row;
  };
  std::size_t slot(uint64_t k) const { return mix(k) & mask_; }
  static uint64_t mix(uint64_t k) {  // splitmix64 finaliser
    k ^= k >> 30;
    k *= 0xbf58476d1ce4e5b9ULL;
    k ^= k >> 27;
    k *= 0x94d049bb133111ebULL;
    return k ^ (k >> 31);
  }
  std::size_t mask_;
  std::vector<Slot> slots_;
};

// The columns of a sorted coordinate list: rows sharing (batch, x, y) are contiguous (coordinates
// are sorted by batch, x, y, z), so a 3x3x3 neighbourhood is 9 column look-ups plus a walk along z,
// not 27 hash probes per voxel; consecutive outputs in one column share the look-ups.
class ColumnIndex {
 public:
  explicit ColumnIndex(const torch::Tensor& coords) : z_(coords.data_ptr<int32_t>() + 3) {
    const int64_t n = coords.size(0);
    const int32_t* c = coords.data_ptr<int32_t>();
    std::vector<int32_t> heads;  // (batch, x, y, 0) of each column
    for (int64_t i = 0; i < n; ++i) {
      const int32_t* r = c + 4 * i;
      if (i == 0 || r[0] != r[-4] || r[1] != r[-3] || r[2] != r[-2]) {
        starts_.push_back(i);
        heads.insert(heads.end(), {r[0], r[1], r[2], 0});
      }
    }
    starts_.push_back(n);
    const auto cols = static_cast<int64_t>(starts_.size() - 1);
    hash_ = std::make_unique<CoordHash>(torch::from_blob(heads.data(), {cols, 4}, torch::kInt32));
  }
  // Rows [begin, end) of column (b, x, y); empty when there is none.
  std::pair<int64_t, int64_t> find(int64_t b, int64_t x, int64_t y) const {
    const int64_t col = hash_->find(b, x, y, 0);
    if (col < 0) return {0, 0};
    return {starts_[static_cast<std::size_t>(col)], starts_[static_cast<std::size_t>(col) + 1]};
  }
  int32_t z(int64_t row) const { return z_[4 * row]; }

 private:
  const int32_t* z_;
  std::vector<int64_t> starts_;
  std::unique_ptr<CoordHash> hash_;
};

int num_offsets(int ksize) { return ksize * ksize * ksize; }

void offset_of(int k, int ksize, int& dx, int& dy, int& dz) {
  const int h = ksize / 2;
  dx = k / (ksize * ksize) - h;
  dy = (k / ksize) % ksize - h;
  dz = k % ksize - h;
}

void finish_map(KernelMap& km, torch::Device device) {
  const int K = static_cast<int>(km.in_cpu.size());
  km.in_idx.resize(K);
  km.out_idx.resize(K);
  km.total_pairs = 0;
  for (int k = 0; k < K; ++k) {
    const int64_t n = static_cast<int64_t>(km.in_cpu[k].size());
    km.total_pairs += n;
    if (n == 0) continue;
    auto opts = torch::TensorOptions().dtype(torch::kInt64);
    km.in_idx[k] = torch::from_blob(km.in_cpu[k].data(), {n}, opts).to(device, /*non_blocking=*/false, /*copy=*/true);
    km.out_idx[k] = torch::from_blob(km.out_cpu[k].data(), {n}, opts).to(device, false, true);
  }
}

}  // namespace

CoordContext::CoordContext(torch::Tensor coords1, int64_t batch_size, torch::Device device)
    : batch_size_(batch_size), device_(device) {
  if (coords1.dim() != 2 || coords1.size(1) != 4 || coords1.scalar_type() != torch::kInt32)
    throw std::invalid_argument("CoordContext: coords must be int32 [N, 4] (batch, x, y, z)");
  if (batch_size < 1 || batch_size > kMaxBatch)
    throw std::invalid_argument("CoordContext: batch size must be in 1.." + std::to_string(kMaxBatch));
  coords1 = coords1.to(torch::kCPU).contiguous();
  const int32_t* c = coords1.data_ptr<int32_t>();
  const int64_t n = coords1.size(0);
  for (int64_t i = 0; i < n; ++i) {
    const int32_t* r = c + 4 * i;
    if (r[0] < 0 || r[0] >= batch_size) throw std::invalid_argument("CoordContext: batch index out of range");
    if (!in_range(r[1]) || !in_range(r[2]) || !in_range(r[3]))
      throw std::invalid_argument(
          "CoordContext: voxel coordinate beyond +-131071 (scan too large for the voxel size?)");
    if (i > 0) {
      const int32_t* p = r - 4;
      if (pack(p[0], p[1], p[2], p[3]) >= pack(r[0], r[1], r[2], r[3]))
        throw std::invalid_argument("CoordContext: coordinates must be unique and sorted (batch, x, y, z)");
    }
  }
  coords_[1] = coords1;
}

const torch::Tensor& CoordContext::coords(int stride) {
  std::lock_guard<std::mutex> lock(mu_);
  if (stride < 1 || (stride & (stride - 1)) != 0)
    throw std::invalid_argument("CoordContext: stride must be a power of two");
  int s = 1;
  while (s < stride) {
    const int next = 2 * s;
    if (!coords_.count(next)) {
      // floor(c / 2), then sort + unique by the packed (order-preserving) key.
      const torch::Tensor& src = coords_.at(s);
      const int64_t n = src.size(0);
      const int32_t* c = src.data_ptr<int32_t>();
      std::vector<uint64_t> keys(static_cast<std::size_t>(n));
      for (int64_t i = 0; i < n; ++i)
        keys[static_cast<std::size_t>(i)] =
            pack(c[4 * i], floordiv2(c[4 * i + 1]), floordiv2(c[4 * i + 2]), floordiv2(c[4 * i + 3]));
      std::sort(keys.begin(), keys.end());
      keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
      std::vector<int32_t> out(keys.size() * 4);
      constexpr uint64_t m18 = (1u << 18) - 1;
      for (std::size_t i = 0; i < keys.size(); ++i) {
        const uint64_t k = keys[i];
        out[4 * i] = static_cast<int32_t>(k >> 54);
        out[4 * i + 1] = static_cast<int32_t>(int64_t((k >> 36) & m18) - kAxisBias);
        out[4 * i + 2] = static_cast<int32_t>(int64_t((k >> 18) & m18) - kAxisBias);
        out[4 * i + 3] = static_cast<int32_t>(int64_t(k & m18) - kAxisBias);
      }
      const int64_t rows = static_cast<int64_t>(keys.size());
      coords_[next] = torch::from_blob(out.data(), {rows, 4}, torch::kInt32).clone();
    }
    s = next;
  }
  return coords_.at(stride);
}

std::vector<int64_t> CoordContext::batch_offsets(int stride) {
  const torch::Tensor& c = coords(stride);
  const int64_t n = c.size(0);
  const int32_t* p = c.data_ptr<int32_t>();
  std::vector<int64_t> off(static_cast<std::size_t>(batch_size_) + 1, n);
  off[0] = 0;
  int64_t b = 0;
  for (int64_t i = 0; i < n; ++i)
    while (b < p[4 * i]) off[static_cast<std::size_t>(++b)] = i;
  // Scans with no rows at this stride get empty ranges.
  for (int64_t k = b + 1; k <= batch_size_; ++k) off[static_cast<std::size_t>(k)] = n;
  return off;
}

const KernelMap& CoordContext::kernel_map(int in_stride, int out_stride, int ksize) {
  if (ksize != 1 && ksize != 3) throw std::invalid_argument("kernel_map: ksize must be 1 or 3");
  if (out_stride != in_stride && out_stride != 2 * in_stride)
    throw std::invalid_argument("kernel_map: out_stride must be in_stride or 2 * in_stride");
  const torch::Tensor& in_c = coords(in_stride);
  const torch::Tensor& out_c = coords(out_stride);
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = maps_.find({in_stride, out_stride, ksize});
    if (it != maps_.end()) return *it->second;
  }
  auto km = std::make_unique<KernelMap>();
  km->in_stride = in_stride;
  km->out_stride = out_stride;
  km->ksize = ksize;
  km->num_in = in_c.size(0);
  km->num_out = out_c.size(0);
  const bool strided = out_stride != in_stride;
  const int K = num_offsets(ksize);
  km->in_cpu.assign(K, {});
  km->out_cpu.assign(K, {});
  if (!strided) {
    // Centre offset of a submanifold conv maps every row to itself.
    km->identity_center = true;
    auto& ic = km->in_cpu[K / 2];
    ic.resize(static_cast<std::size_t>(km->num_in));
    for (int64_t i = 0; i < km->num_in; ++i) ic[static_cast<std::size_t>(i)] = i;
    km->out_cpu[K / 2] = ic;
  }
  if (ksize == 3 || strided) {
    const ColumnIndex cols(in_c);
    const int64_t n_out = km->num_out;
    const int32_t* oc = out_c.data_ptr<int32_t>();
    const int scale = strided ? 2 : 1, h = ksize / 2;
    // Each thread takes one contiguous range of outputs and collects its pairs per offset; the
    // ranges are concatenated in order, so every offset's pairs stay sorted by output row (and,
    // within one output, the order of offsets does not matter: each offset has its own list).
    std::vector<std::vector<std::vector<int64_t>>> tin, tout;  // [thread][offset]
#pragma omp parallel
    {
#pragma omp single
      {
        tin.resize(static_cast<std::size_t>(omp_get_num_threads()));
        tout.resize(tin.size());
      }
      const std::size_t t = static_cast<std::size_t>(omp_get_thread_num());
      auto& my_in = tin[t];
      auto& my_out = tout[t];
      my_in.assign(K, {});
      my_out.assign(K, {});
      // The 3x3 (or 1x1) input columns around the current output column, and in each the first
      // row not below the current window (outputs of a column come in increasing z).
      int64_t beg[9], end[9];
      const int32_t* col_of = nullptr;  // output row whose column `beg/end` describe
#pragma omp for schedule(static)
      for (int64_t o = 0; o < n_out; ++o) {
        const int32_t* r = oc + 4 * o;
        if (!col_of || r[0] != col_of[0] || r[1] != col_of[1] || r[2] != col_of[2]) {
          for (int j = 0; j < ksize * ksize; ++j) {
            const auto [b0, e0] =
                cols.find(r[0], int64_t(r[1]) * scale + j / ksize - h, int64_t(r[2]) * scale + j % ksize - h);
            beg[j] = b0;
            end[j] = e0;
          }
          col_of = r;
        }
        const int64_t zc = int64_t(r[3]) * scale;
        for (int j = 0; j < ksize * ksize; ++j) {
          while (beg[j] < end[j] && cols.z(beg[j]) < zc - h) ++beg[j];
          for (int64_t i = beg[j]; i < end[j] && cols.z(i) <= zc + h; ++i) {
            const int k = j * ksize + static_cast<int>(cols.z(i) - zc) + h;  // (dx, dy, dz) order of offset_of
            if (!strided && k == K / 2) continue;
            my_in[k].push_back(i);
            my_out[k].push_back(o);
          }
        }
      }
    }
#pragma omp parallel for schedule(dynamic, 1)
    for (int k = 0; k < K; ++k) {
      if (!strided && k == K / 2) continue;
      auto& iv = km->in_cpu[k];
      auto& ov = km->out_cpu[k];
      std::size_t n = 0;
      for (const auto& v : tin) n += v[k].size();
      iv.reserve(n);
      ov.reserve(n);
      for (std::size_t t = 0; t < tin.size(); ++t) {
        iv.insert(iv.end(), tin[t][k].begin(), tin[t][k].end());
        ov.insert(ov.end(), tout[t][k].begin(), tout[t][k].end());
      }
    }
  }
  finish_map(*km, device_);
  std::lock_guard<std::mutex> lock(mu_);
  auto& slot = maps_[{in_stride, out_stride, ksize}];
  if (!slot) slot = std::move(km);  // another thread may have built it meanwhile: keep the first
  return *slot;
}

KernelMap brute_force_kernel_map(const torch::Tensor& in_coords, const torch::Tensor& out_coords, int ksize,
                                 bool strided) {
  KernelMap km;
  km.ksize = ksize;
  km.num_in = in_coords.size(0);
  km.num_out = out_coords.size(0);
  const int K = num_offsets(ksize);
  km.in_cpu.assign(K, {});
  km.out_cpu.assign(K, {});
  auto ic = in_coords.accessor<int32_t, 2>();
  auto oc = out_coords.accessor<int32_t, 2>();
  const int scale = strided ? 2 : 1;
  for (int k = 0; k < K; ++k) {
    int dx, dy, dz;
    offset_of(k, ksize, dx, dy, dz);
    for (int64_t o = 0; o < km.num_out; ++o)
      for (int64_t i = 0; i < km.num_in; ++i)
        if (ic[i][0] == oc[o][0] && ic[i][1] == oc[o][1] * scale + dx && ic[i][2] == oc[o][2] * scale + dy &&
            ic[i][3] == oc[o][3] * scale + dz) {
          km.in_cpu[k].push_back(i);
          km.out_cpu[k].push_back(o);
        }
  }
  finish_map(km, torch::kCPU);
  return km;
}

SparseTensor make_sparse(const std::vector<const std::vector<Eigen::Vector3i>*>& scans, torch::Tensor feats) {
  if (scans.empty()) throw std::invalid_argument("make_sparse: no scans");
  int64_t n = 0;
  for (const auto* s : scans) n += static_cast<int64_t>(s->size());
  if (feats.dim() != 2 || feats.size(0) != n)
    throw std::invalid_argument("make_sparse: feats must be [" + std::to_string(n) + ", C]");
  torch::Tensor coords = torch::empty({n, 4}, torch::kInt32);
  int32_t* c = coords.data_ptr<int32_t>();
  int64_t row = 0;
  for (std::size_t b = 0; b < scans.size(); ++b)
    for (const Eigen::Vector3i& v : *scans[b]) {
      c[4 * row] = static_cast<int32_t>(b);
      c[4 * row + 1] = v.x();
      c[4 * row + 2] = v.y();
      c[4 * row + 3] = v.z();
      ++row;
    }
  auto ctx = std::make_shared<CoordContext>(coords, static_cast<int64_t>(scans.size()), feats.device());
  return {feats, 1, ctx};
}

SparseTensor make_input(const std::vector<const VoxelGrid*>& scans, torch::Device device) {
  std::vector<const std::vector<Eigen::Vector3i>*> coords;
  int64_t n = 0;
  for (const VoxelGrid* g : scans) {
    coords.push_back(&g->coords);
    n += static_cast<int64_t>(g->size());
  }
  torch::Tensor f = torch::empty({n, 3}, torch::kFloat32);
  float* p = f.data_ptr<float>();
  for (const VoxelGrid* g : scans)
    for (const Eigen::Vector3f& m : g->mean) {
      *p++ = m.x();
      *p++ = m.y();
      *p++ = m.z();
    }
  return make_sparse(coords, f.to(device));
}

torch::Tensor sparse_conv(const torch::Tensor& feats, const KernelMap& km, const torch::Tensor& weight,
                          const torch::Tensor& bias) {
  const int K = static_cast<int>(km.in_idx.size());
  const int c = K / 2;
  torch::Tensor out;
  if (km.identity_center)
    out = torch::addmm(bias, feats, weight[c]);
  else
    out = bias.unsqueeze(0).repeat({km.num_out, 1});
  for (int k = 0; k < K; ++k) {
    if ((km.identity_center && k == c) || !km.in_idx[k].defined()) continue;
    out = out.index_add(0, km.out_idx[k], feats.index_select(0, km.in_idx[k]).mm(weight[k]));
  }
  return out;
}

SparseConv3dImpl::SparseConv3dImpl(int cin_, int cout_, int ksize_, int stride_)
    : cin(cin_), cout(cout_), ksize(ksize_), stride(stride_) {
  if ((ksize != 1 && ksize != 3) || (stride != 1 && stride != 2) || cin < 1 || cout < 1)
    throw std::invalid_argument("SparseConv3d: ksize 1|3, stride 1|2, channels >= 1");
  const int K = num_offsets(ksize);
  // Kaiming-uniform (ReLU gain) over the fan-in of all offsets, as for a dense conv; there is no
  // normalisation layer, so the scale matters.
  const double fan_in = double(K) * cin;
  const double bound = std::sqrt(6.0 / fan_in);
  weight = register_parameter("weight", torch::empty({K, cin, cout}).uniform_(-bound, bound));
  const double bb = 1.0 / std::sqrt(fan_in);
  bias = register_parameter("bias", torch::empty({cout}).uniform_(-bb, bb));
}

SparseTensor SparseConv3dImpl::forward(const SparseTensor& x) {
  if (x.feats.dim() != 2 || x.feats.size(1) != cin)
    throw std::invalid_argument("SparseConv3d: expected " + std::to_string(cin) + " input channels");
  const int out_stride = x.stride * stride;
  const KernelMap& km = x.ctx->kernel_map(x.stride, out_stride, ksize);
  torch::Tensor y;
  if (fused && !torch::GradMode::is_enabled() && x.feats.device().is_cpu())
    y = sparse_conv_fused(x.feats, km, weight, bias);
  else
    y = sparse_conv(x.feats, km, weight, bias);
  return {y, out_stride, x.ctx};
}

int64_t SparseConv3dImpl::flops(const KernelMap& km) const { return 2 * km.total_pairs * int64_t(cin) * cout; }

}  // namespace reloc::models
