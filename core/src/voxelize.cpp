#include "reloc/core/voxelize.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <stdexcept>
#include <utility>

namespace reloc {
namespace {

// 21 bits per axis: +-2^20 voxels (262 km at 0.25 m). Packing (x, y, z) high to low makes the key
// order equal to lexicographic coordinate order, so one sort gives the deterministic output order.
constexpr int64_t kOffset = int64_t{1} << 20;
constexpr int64_t kMask = (int64_t{1} << 21) - 1;
constexpr uint64_t kInvalid = ~uint64_t{0};

inline bool in_range(int64_t c) { return c >= -kOffset && c < kOffset; }

inline uint64_t pack(int64_t x, int64_t y, int64_t z) {
  return (static_cast<uint64_t>(x + kOffset) << 42) | (static_cast<uint64_t>(y + kOffset) << 21) |
         static_cast<uint64_t>(z + kOffset);
}

inline Eigen::Vector3i unpack(uint64_t k) {
  return {static_cast<int>(static_cast<int64_t>((k >> 42) & kMask) - kOffset),
          static_cast<int>(static_cast<int64_t>((k >> 21) & kMask) - kOffset),
          static_cast<int>(static_cast<int64_t>(k & kMask) - kOffset)};
}

inline int floor_div(int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

// LSD radix sort on the low `bits` bits, 11 bits per pass: a scan's keys fit in ~50 bits, so this
// beats std::sort several times over (voxelization is on the query's critical path).
void radix_sort(std::vector<uint64_t>& v, int bits) {
  std::vector<uint64_t> tmp(v.size());
  for (int shift = 0; shift < bits; shift += 11) {
    std::size_t count[2049] = {0};
    for (uint64_t x : v) ++count[((x >> shift) & 2047) + 1];
    for (int i = 0; i < 2048; ++i) count[i + 1] += count[i];
    for (uint64_t x : v) tmp[count[(x >> shift) & 2047]++] = x;
    v.swap(tmp);
  }
}

inline int bits_for(uint64_t range) {
  int b = 0;
  while (b < 64 && (uint64_t{1} << b) <= range) ++b;
  return b;
}

// Sorted (key, index) pairs; within a run indices ascend, so the first is first in input order.
// Keys are re-based to the occupied bounding box so (key, index) packs into one uint64.
std::vector<std::pair<uint64_t, int>> sorted_keys(const std::vector<uint64_t>& keys) {
  uint64_t lo[3] = {~uint64_t{0}, ~uint64_t{0}, ~uint64_t{0}}, hi[3] = {0, 0, 0};
  std::size_t valid = 0;
  for (uint64_t k : keys) {
    if (k == kInvalid) continue;
    ++valid;
    for (int a = 0; a < 3; ++a) {
      const uint64_t c = (k >> (42 - 21 * a)) & kMask;
      lo[a] = std::min(lo[a], c);
      hi[a] = std::max(hi[a], c);
    }
  }
  std::vector<std::pair<uint64_t, int>> kv;
  kv.reserve(valid);
  if (valid == 0) return kv;
  const int ib = bits_for(keys.size());
  int ab[3];
  for (int a = 0; a < 3; ++a) ab[a] = bits_for(hi[a] - lo[a]);
  if (ib + ab[0] + ab[1] + ab[2] <= 64) {
    std::vector<uint64_t> packed;
    packed.reserve(valid);
    for (std::size_t i = 0; i < keys.size(); ++i) {
      const uint64_t k = keys[i];
      if (k == kInvalid) continue;
      uint64_t r = 0;
      for (int a = 0; a < 3; ++a) r = (r << ab[a]) | (((k >> (42 - 21 * a)) & kMask) - lo[a]);
      packed.push_back((r << ib) | i);
    }
    radix_sort(packed, ib + ab[0] + ab[1] + ab[2]);
    const uint64_t imask = (uint64_t{1} << ib) - 1;
    for (uint64_t x : packed) {
      const int i = static_cast<int>(x & imask);
      kv.emplace_back(keys[i], i);
    }
    return kv;
  }
  for (std::size_t i = 0; i < keys.size(); ++i)
    if (keys[i] != kInvalid) kv.emplace_back(keys[i], static_cast<int>(i));
  std::sort(kv.begin(), kv.end());
  return kv;
}

}  // namespace

VoxelGrid voxelize(const std::vector<Eigen::Vector3f>& points, float voxel_size) {
  if (!(voxel_size > 0.f) || !std::isfinite(voxel_size))
    throw std::invalid_argument("voxelize: voxel_size must be > 0, got " + std::to_string(voxel_size));
  const std::size_t n = points.size();
  std::vector<uint64_t> keys(n);
  const double inv = 1.0 / voxel_size;
#pragma omp parallel for schedule(static) if (n > 50000)
  for (std::ptrdiff_t i = 0; i < static_cast<std::ptrdiff_t>(n); ++i) {
    const Eigen::Vector3f& p = points[i];
    if (!p.allFinite()) {
      keys[i] = kInvalid;
      continue;
    }
    const int64_t x = static_cast<int64_t>(std::floor(p.x() * inv));
    const int64_t y = static_cast<int64_t>(std::floor(p.y() * inv));
    const int64_t z = static_cast<int64_t>(std::floor(p.z() * inv));
    keys[i] = (in_range(x) && in_range(y) && in_range(z)) ? pack(x, y, z) : kInvalid;
  }
  const auto kv = sorted_keys(keys);

  VoxelGrid g;
  g.voxel_size = voxel_size;
  g.point_to_voxel.assign(n, -1);
  // Sized up front, and each voxel's run (contiguous after the sort) is reduced in one go: growing
  // the outputs by doubling, plus a sums array, was a third of the time on 1 M voxels (page faults).
  std::size_t voxels = 0;
  for (std::size_t i = 0; i < kv.size(); ++i) voxels += (i == 0 || kv[i].first != kv[i - 1].first);
  g.coords.reserve(voxels);
  g.representative.reserve(voxels);
  g.counts.reserve(voxels);
  g.mean.reserve(voxels);
  for (std::size_t i = 0; i < kv.size();) {
    const int v = static_cast<int>(g.coords.size());
    g.coords.push_back(unpack(kv[i].first));
    g.representative.push_back(points[kv[i].second]);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    std::size_t j = i;
    for (; j < kv.size() && kv[j].first == kv[i].first; ++j) {
      g.point_to_voxel[kv[j].second] = v;
      sum += points[kv[j].second].cast<double>();
    }
    const int count = static_cast<int>(j - i);
    g.counts.push_back(count);
    g.mean.push_back((sum / count).cast<float>());
    i = j;
  }
  return g;
}

Eigen::Vector3i coarse_coord(const Eigen::Vector3i& c, int stride) {
  return {floor_div(c.x(), stride), floor_div(c.y(), stride), floor_div(c.z(), stride)};
}

PooledCells pool_to_stride(const std::vector<Eigen::Vector3i>& fine, int stride) {
  if (stride <= 0) throw std::invalid_argument("pool_to_stride: stride must be > 0");
  std::vector<uint64_t> keys(fine.size());
  for (std::size_t i = 0; i < fine.size(); ++i) {
    const Eigen::Vector3i c = coarse_coord(fine[i], stride);
    keys[i] = pack(c.x(), c.y(), c.z());
  }
  const auto kv = sorted_keys(keys);
  PooledCells p;
  p.stride = stride;
  p.fine_to_coarse.assign(fine.size(), -1);
  for (std::size_t i = 0; i < kv.size(); ++i) {
    if (i == 0 || kv[i].first != kv[i - 1].first) {
      p.coords.push_back(unpack(kv[i].first));
      p.counts.push_back(0);
    }
    const int c = static_cast<int>(p.coords.size()) - 1;
    p.fine_to_coarse[kv[i].second] = c;
    p.counts[c] += 1;
  }
  return p;
}

std::vector<Eigen::Vector3f> pool_mean(const PooledCells& cells, const std::vector<Eigen::Vector3f>& values) {
  if (values.size() != cells.fine_to_coarse.size())
    throw std::invalid_argument("pool_mean: " + std::to_string(values.size()) + " values for " +
                                std::to_string(cells.fine_to_coarse.size()) + " fine voxels");
  std::vector<Eigen::Vector3d> sums(cells.coords.size(), Eigen::Vector3d::Zero());
  for (std::size_t i = 0; i < values.size(); ++i) sums[cells.fine_to_coarse[i]] += values[i].cast<double>();
  std::vector<Eigen::Vector3f> out(sums.size());
  for (std::size_t c = 0; c < sums.size(); ++c) out[c] = (sums[c] / cells.counts[c]).cast<float>();
  return out;
}

}  // namespace reloc
