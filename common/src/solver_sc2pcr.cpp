// SC2-PCR (Chen et al., "SC^2-PCR: A Second Order Spatial Compatibility for Efficient and Robust
// Point Cloud Registration", CVPR 2022), following the authors' reference code (SC2_PCR.py):
//  1. cross distance c_ij = | ‖p_i - p_j‖ - ‖q_i - q_j‖ | for all pairs of used correspondences;
//     soft first-order compatibility S_ij = max(0, 1 - c_ij^2 / d_thre^2), hard H_ij = c_ij < d_thre,
//     tight T_ij = c_ij < d_thre / 2 (kept as bit rows; S as a sparse matrix, it is zero where H is);
//  2. seed confidence = leading eigenvector of S (power iteration from ones, early stop as
//     torch.allclose); seeds = local maxima of the confidence among source neighbours closer than
//     nms_radius, the top floor(seed_ratio * N) by confidence (non-maxima fill up, best first, when
//     there are too few maxima: the reference's argsort order there is arbitrary);
//  3. second-order compatibility of each seed s: SC2_sj = H_sj * sum_k T_sk T_kj (AND + popcount of
//     bit rows: exactly the reference's matmul of 0/1 matrices, without the N x N x N product);
//  4. consensus set: the k1 correspondences with the largest SC2_s· (seed first, ties by index;
//     only SC2 > 0, i.e. compatible ones); then within it the k2 with the most H-neighbours in the
//     set; weights = leading eigenvector of the set's soft compatibility (zero diagonal) normalised
//     to sum 1; weighted Kabsch gives the seed's hypothesis;
//  5. the hypothesis with the most inliers (residual < inlier_threshold) over the used
//     correspondences wins (ties: the better-ranked seed); optional post-refinement (iterated
//     weighted Kabsch, weights 1 / (1 + (r/thr)^2), up to 20 rounds) on all finite inputs.
// Subsampling when more than max_correspondences finite pairs are given: a seeded uniform random
// subset (solver_detail::subsample_indices). Inliers, residual and covariance are then evaluated on
// ALL finite input pairs, with indices into the caller's vectors.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

#ifdef _OPENMP
#include <omp.h>
#endif
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "solver_internal.hpp"

namespace reloc {
namespace {

using solver_detail::CleanSet;
using solver_detail::FloatSet;

// N x N bit matrix, one row of `words` 64-bit words per correspondence.
struct BitMatrix {
  int n = 0, words = 0;
  std::vector<uint64_t> bits;
  void resize(int rows) {
    n = rows;
    words = (rows + 63) / 64;
    bits.assign(static_cast<size_t>(n) * words, 0);
  }
  uint64_t* row(int i) { return bits.data() + static_cast<size_t>(i) * words; }
  const uint64_t* row(int i) const { return bits.data() + static_cast<size_t>(i) * words; }
  bool test(int i, int j) const { return (row(i)[j >> 6] >> (j & 63)) & 1u; }
};

// Soft compatibility rows [r0, r1) in CSR form; one block per thread chunk.
struct CsrBlock {
  int r0 = 0, r1 = 0;
  std::vector<int> begin;  // r1 - r0 + 1 offsets
  std::vector<int> col;
  std::vector<float> val;
};

struct Workspace {
  FloatSet fs;
  BitMatrix hard, tight, nearby;
  std::vector<CsrBlock> csr;
  std::vector<float> score, next;
};

// Row i of the cross-distance test: fills the hard/tight/near bit rows and the cross distances
// (cbuf, length fs.padded). Padding columns are masked off.
void compat_row(const FloatSet& fs, int i, float d, float d_tight, float r2, uint64_t* hard,
                uint64_t* tight, uint64_t* nearby, float* cbuf) {
  const int words = (fs.n + 63) / 64;
  const float* px = fs.px.data();
  const float* py = fs.py.data();
  const float* pz = fs.pz.data();
  const float* qx = fs.qx.data();
  const float* qy = fs.qy.data();
  const float* qz = fs.qz.data();
#if defined(__SSE2__)
  const __m128 pxi = _mm_set1_ps(px[i]), pyi = _mm_set1_ps(py[i]), pzi = _mm_set1_ps(pz[i]);
  const __m128 qxi = _mm_set1_ps(qx[i]), qyi = _mm_set1_ps(qy[i]), qzi = _mm_set1_ps(qz[i]);
  const __m128 vd = _mm_set1_ps(d), vdt = _mm_set1_ps(d_tight), vr2 = _mm_set1_ps(r2);
  const __m128 sign = _mm_set1_ps(-0.0f);
  for (int w = 0; w < words; ++w) {
    uint64_t h = 0, t = 0, nb = 0;
    for (int b = 0; b < 64; b += 4) {
      const int j = w * 64 + b;
      const __m128 dx = _mm_sub_ps(_mm_loadu_ps(px + j), pxi);
      const __m128 dy = _mm_sub_ps(_mm_loadu_ps(py + j), pyi);
      const __m128 dz = _mm_sub_ps(_mm_loadu_ps(pz + j), pzi);
      const __m128 ex = _mm_sub_ps(_mm_loadu_ps(qx + j), qxi);
      const __m128 ey = _mm_sub_ps(_mm_loadu_ps(qy + j), qyi);
      const __m128 ez = _mm_sub_ps(_mm_loadu_ps(qz + j), qzi);
      const __m128 a2 = _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz));
      const __m128 b2 = _mm_add_ps(_mm_add_ps(_mm_mul_ps(ex, ex), _mm_mul_ps(ey, ey)), _mm_mul_ps(ez, ez));
      const __m128 c = _mm_andnot_ps(sign, _mm_sub_ps(_mm_sqrt_ps(a2), _mm_sqrt_ps(b2)));
      _mm_storeu_ps(cbuf + j, c);
      h |= static_cast<uint64_t>(_mm_movemask_ps(_mm_cmplt_ps(c, vd))) << b;
      t |= static_cast<uint64_t>(_mm_movemask_ps(_mm_cmplt_ps(c, vdt))) << b;
      nb |= static_cast<uint64_t>(_mm_movemask_ps(_mm_cmplt_ps(a2, vr2))) << b;
    }
    hard[w] = h;
    tight[w] = t;
    nearby[w] = nb;
  }
#else
  for (int w = 0; w < words; ++w) {
    uint64_t h = 0, t = 0, nb = 0;
    for (int b = 0; b < 64; ++b) {
      const int j = w * 64 + b;
      const float a2 = (px[j] - px[i]) * (px[j] - px[i]) + (py[j] - py[i]) * (py[j] - py[i]) +
                       (pz[j] - pz[i]) * (pz[j] - pz[i]);
      const float b2 = (qx[j] - qx[i]) * (qx[j] - qx[i]) + (qy[j] - qy[i]) * (qy[j] - qy[i]) +
                       (qz[j] - qz[i]) * (qz[j] - qz[i]);
      const float c = std::fabs(std::sqrt(a2) - std::sqrt(b2));
      cbuf[j] = c;
      h |= static_cast<uint64_t>(c < d) << b;
      t |= static_cast<uint64_t>(c < d_tight) << b;
      nb |= static_cast<uint64_t>(a2 < r2) << b;
    }
    hard[w] = h;
    tight[w] = t;
    nearby[w] = nb;
  }
#endif
  if (fs.n % 64 != 0) {
    const uint64_t mask = (uint64_t{1} << (fs.n % 64)) - 1;
    hard[words - 1] &= mask;
    tight[words - 1] &= mask;
    nearby[words - 1] &= mask;
  }
}

struct Candidate {
  int sc2;
  int j;
};

// Second-order compatibility of seed s with every j it is hard-compatible with:
// SC2_sj = popcount(T_s & T_j). Cloned for popcnt, which the x86-64 baseline lacks.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
__attribute__((target_clones("popcnt", "default")))
#endif
int seed_sc2(const BitMatrix& hard, const BitMatrix& tight, int s, Candidate* out) {
  const uint64_t* hs = hard.row(s);
  const uint64_t* ts = tight.row(s);
  const int words = hard.words;
  int m = 0;
  for (int w = 0; w < words; ++w) {
    uint64_t bits = hs[w];
    while (bits) {
      const int j = w * 64 + __builtin_ctzll(bits);
      bits &= bits - 1;
      const uint64_t* tj = tight.row(j);
      int c = 0;
      for (int k = 0; k < words; ++k) c += __builtin_popcountll(ts[k] & tj[k]);
      if (c > 0) out[m++] = {j == s ? std::numeric_limits<int>::max() : c, j};
    }
  }
  return m;
}

int num_chunks() {
#ifdef _OPENMP
  return std::max(1, omp_get_max_threads());
#else
  return 1;
#endif
}

// Power iteration as in the reference: start at ones, normalise by (‖y‖ + 1e-6), stop when
// allclose(y, v) (rtol 1e-5, atol 1e-8). The dense variant serves the small consensus sets.
void leading_eigenvector_dense(const float* m, int n, int iterations, float* v, float* y) {
  std::fill(v, v + n, 1.f);
  for (int it = 0; it < iterations; ++it) {
    double norm = 0;
    for (int a = 0; a < n; ++a) {
      float s = 0;
      for (int b = 0; b < n; ++b) s += m[a * n + b] * v[b];
      y[a] = s;
      norm += static_cast<double>(s) * s;
    }
    const float inv = static_cast<float>(1.0 / (std::sqrt(norm) + 1e-6));
    bool close = true;
    for (int a = 0; a < n; ++a) {
      y[a] *= inv;
      close = close && std::fabs(y[a] - v[a]) <= 1e-8f + 1e-5f * std::fabs(v[a]);
    }
    std::copy(y, y + n, v);
    if (close) break;
  }
}

// Builds the bit rows and the sparse soft matrix (parallel over row chunks).
void build_compatibility(Workspace& ws, double d_thre, double nms_radius) {
  const FloatSet& fs = ws.fs;
  const int n = fs.n, chunks = num_chunks();
  ws.hard.resize(n);
  ws.tight.resize(n);
  ws.nearby.resize(n);
  ws.csr.resize(chunks);
  const float d = static_cast<float>(d_thre), dt = static_cast<float>(d_thre / 2);
  const float r2 = static_cast<float>(nms_radius * nms_radius);
  const float inv_d2 = 1.f / (d * d);
#pragma omp parallel for schedule(static, 1)
  for (int c = 0; c < chunks; ++c) {
    CsrBlock& blk = ws.csr[c];
    blk.r0 = static_cast<int>(static_cast<long long>(n) * c / chunks);
    blk.r1 = static_cast<int>(static_cast<long long>(n) * (c + 1) / chunks);
    blk.begin.assign(1, 0);
    blk.col.clear();
    blk.val.clear();
    std::vector<float> cbuf(fs.padded);
    for (int i = blk.r0; i < blk.r1; ++i) {
      uint64_t* h = ws.hard.row(i);
      compat_row(fs, i, d, dt, r2, h, ws.tight.row(i), ws.nearby.row(i), cbuf.data());
      for (int w = 0; w < ws.hard.words; ++w) {
        for (uint64_t bits = h[w]; bits; bits &= bits - 1) {
          const int j = w * 64 + __builtin_ctzll(bits);
          blk.col.push_back(j);
          blk.val.push_back(1.f - cbuf[j] * cbuf[j] * inv_d2);
        }
      }
      blk.begin.push_back(static_cast<int>(blk.col.size()));
    }
  }
}

// Leading eigenvector of the sparse soft compatibility matrix into ws.score.
void seed_confidence(Workspace& ws, int iterations) {
  const int n = ws.fs.n, chunks = static_cast<int>(ws.csr.size());
  ws.score.assign(n, 1.f);
  ws.next.assign(n, 0.f);
  for (int it = 0; it < iterations; ++it) {
    double norm = 0;
#pragma omp parallel for schedule(static, 1) reduction(+ : norm)
    for (int c = 0; c < chunks; ++c) {
      const CsrBlock& blk = ws.csr[c];
      for (int i = blk.r0; i < blk.r1; ++i) {
        float s = 0;
        for (int e = blk.begin[i - blk.r0]; e < blk.begin[i - blk.r0 + 1]; ++e) s += blk.val[e] * ws.score[blk.col[e]];
        ws.next[i] = s;
        norm += static_cast<double>(s) * s;
      }
    }
    const float inv = static_cast<float>(1.0 / (std::sqrt(norm) + 1e-6));
    bool close = true;
    for (int i = 0; i < n; ++i) {
      ws.next[i] *= inv;
      close = close && std::fabs(ws.next[i] - ws.score[i]) <= 1e-8f + 1e-5f * std::fabs(ws.score[i]);
    }
    ws.score.swap(ws.next);
    if (close) break;
  }
}

// NMS + top-k seeds, best first.
std::vector<int> pick_seeds(const Workspace& ws, double seed_ratio) {
  const int n = ws.fs.n;
  std::vector<char> is_max(n, 1);
#pragma omp parallel for schedule(static)
  for (int i = 0; i < n; ++i) {
    const uint64_t* row = ws.nearby.row(i);
    for (int w = 0; w < ws.nearby.words && is_max[i]; ++w)
      for (uint64_t bits = row[w]; bits; bits &= bits - 1)
        if (ws.score[w * 64 + __builtin_ctzll(bits)] > ws.score[i]) {
          is_max[i] = 0;
          break;
        }
  }
  std::vector<int> order(n);
  for (int i = 0; i < n; ++i) order[i] = i;
  const int m = std::max(1, std::min(n, static_cast<int>(n * seed_ratio)));
  auto better = [&](int a, int b) {
    if (is_max[a] != is_max[b]) return is_max[a] > is_max[b];
    if (ws.score[a] != ws.score[b]) return ws.score[a] > ws.score[b];
    return a < b;
  };
  std::partial_sort(order.begin(), order.begin() + m, order.end(), better);
  order.resize(m);
  return order;
}

// Per-thread scratch for the seed loop (allocated once per call, not per seed).
struct SeedScratch {
  std::vector<Candidate> cand;
  std::vector<int> set1, set2, local;
  std::vector<float> m, v, y;
  std::vector<double> w;
  std::vector<Eigen::Vector3d> s, d;
};

// The hypothesis of one seed; false if its consensus set is too small or degenerate.
bool seed_hypothesis(const Workspace& ws, const CleanSet& set, const std::vector<int>& used, int seed,
                     const Sc2PcrParams& p, SeedScratch& sc, Eigen::Isometry3d& pose) {
  const FloatSet& fs = ws.fs;
  int m = seed_sc2(ws.hard, ws.tight, seed, sc.cand.data());
  if (m < 3) return false;
  const int k1 = std::min(p.k1, m);
  auto by_sc2 = [](const Candidate& a, const Candidate& b) { return a.sc2 != b.sc2 ? a.sc2 > b.sc2 : a.j < b.j; };
  std::partial_sort(sc.cand.begin(), sc.cand.begin() + k1, sc.cand.begin() + m, by_sc2);
  sc.set1.resize(k1);
  for (int a = 0; a < k1; ++a) sc.set1[a] = sc.cand[a].j;
  // Stage 2: rank by the number of hard-compatible members of the set (the reference's
  // local_hard[:1] @ local_hard; every member is compatible with the seed at set1[0]).
  sc.local.resize(k1);
  for (int b = 0; b < k1; ++b) {
    int cnt = 0;
    for (int a = 0; a < k1; ++a) cnt += ws.hard.test(sc.set1[a], sc.set1[b]) ? 1 : 0;
    sc.local[b] = cnt;
  }
  const int k2 = std::min(p.k2, k1);
  sc.set2.resize(k1);
  for (int b = 0; b < k1; ++b) sc.set2[b] = b;
  std::partial_sort(sc.set2.begin(), sc.set2.begin() + k2, sc.set2.end(), [&](int a, int b) {
    return sc.local[a] != sc.local[b] ? sc.local[a] > sc.local[b] : a < b;
  });
  // Soft compatibility of the final set, zero diagonal; its leading eigenvector gives weights.
  sc.m.assign(static_cast<size_t>(k2) * k2, 0.f);
  const float inv_d2 = static_cast<float>(1.0 / (p.d_thre * p.d_thre));
  for (int a = 0; a < k2; ++a) {
    const int ia = sc.set1[sc.set2[a]];
    for (int b = a + 1; b < k2; ++b) {
      const int ib = sc.set1[sc.set2[b]];
      const float dp = std::sqrt((fs.px[ia] - fs.px[ib]) * (fs.px[ia] - fs.px[ib]) +
                                 (fs.py[ia] - fs.py[ib]) * (fs.py[ia] - fs.py[ib]) +
                                 (fs.pz[ia] - fs.pz[ib]) * (fs.pz[ia] - fs.pz[ib]));
      const float dq = std::sqrt((fs.qx[ia] - fs.qx[ib]) * (fs.qx[ia] - fs.qx[ib]) +
                                 (fs.qy[ia] - fs.qy[ib]) * (fs.qy[ia] - fs.qy[ib]) +
                                 (fs.qz[ia] - fs.qz[ib]) * (fs.qz[ia] - fs.qz[ib]));
      const float c = dp - dq;
      const float val = std::max(0.f, 1.f - c * c * inv_d2);
      sc.m[a * k2 + b] = sc.m[b * k2 + a] = val;
    }
  }
  sc.v.resize(k2);
  sc.y.resize(k2);
  leading_eigenvector_dense(sc.m.data(), k2, p.power_iterations, sc.v.data(), sc.y.data());
  double wsum = 0;
  for (int a = 0; a < k2; ++a) wsum += sc.v[a];
  sc.w.resize(k2);
  sc.s.resize(k2);
  sc.d.resize(k2);
  for (int a = 0; a < k2; ++a) {
    const int i = used[sc.set1[sc.set2[a]]];
    sc.w[a] = sc.v[a] / (wsum + 1e-6);
    sc.s[a] = set.src[i];
    sc.d[a] = set.dst[i];
  }
  return solver_detail::kabsch(sc.s.data(), sc.d.data(), sc.w.data(), k2, pose);
}

}  // namespace

SolverResult solve_sc2pcr(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                          const Sc2PcrParams& params) {
  if (const std::string err = params.validate(); !err.empty())
    throw std::invalid_argument("Sc2PcrParams: " + err);
  const auto t0 = std::chrono::steady_clock::now();
  SolverResult res;
  res.num_correspondences = static_cast<int>(src.size());
  CleanSet set;
  if (std::string why = solver_detail::sanitize(src, dst, set); !why.empty()) {
    res.reason = std::move(why);
    res.time_ms = solver_detail::elapsed_ms(t0);
    return res;
  }
  const std::vector<int> used = solver_detail::subsample_indices(
      static_cast<int>(set.src.size()), params.max_correspondences, params.seed);
  res.num_used = static_cast<int>(used.size());

  // Reused across calls from the same thread: avoids re-faulting megabytes of bit rows.
  // (A reference: inside OpenMP regions the name of a thread_local would mean each worker's own.)
  thread_local Workspace tl_workspace;
  Workspace& ws = tl_workspace;
  ws.fs.build(set, used);
  const double nms_radius = params.nms_radius > 0 ? params.nms_radius : params.d_thre / 2;
  build_compatibility(ws, params.d_thre, nms_radius);
  seed_confidence(ws, params.power_iterations);
  const std::vector<int> seeds = pick_seeds(ws, params.seed_ratio);

  const int ns = static_cast<int>(seeds.size());
  std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>> poses(ns);
  std::vector<int> fitness(ns, -1);
#pragma omp parallel
  {
    SeedScratch sc;
    sc.cand.resize(ws.fs.n);
#pragma omp for schedule(dynamic, 4)
    for (int k = 0; k < ns; ++k) {
      if (seed_hypothesis(ws, set, used, seeds[k], params, sc, poses[k]))
        fitness[k] = solver_detail::count_inliers(ws.fs, poses[k], params.inlier_threshold);
    }
  }
  int best = -1;
  for (int k = 0; k < ns; ++k) {
    if (fitness[k] >= 0) ++res.iterations;
    if (fitness[k] > (best < 0 ? -1 : fitness[best])) best = k;
  }
  if (best < 0 || fitness[best] < 3) {
    res.reason = best < 0 ? "no seed produced a hypothesis (consensus sets degenerate)"
                          : "no hypothesis with >= 3 inliers";
    res.time_ms = solver_detail::elapsed_ms(t0);
    return res;
  }
  Eigen::Isometry3d pose = poses[best];
  if (params.refine) pose = solver_detail::refine_pose(set, pose, params.inlier_threshold);
  solver_detail::finalize(set, pose, params.inlier_threshold, res);
  res.time_ms = solver_detail::elapsed_ms(t0);
  return res;
}

}  // namespace reloc
