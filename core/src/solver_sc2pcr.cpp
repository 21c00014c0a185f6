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
// Cost: only the upper triangle of the pairwise test is computed (AVX-512 where available), H and
// T are mirrored by 64x64 bit transposes; OpenMP runs the pairwise rows, the power steps (8 fixed
// row blocks) and the seeds. Results do not depend on the thread count.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

#include "solver_sc2pcr_kernels.hpp"

namespace reloc {
namespace {

using solver_detail::BitMatrix;
using solver_detail::CleanSet;
using solver_detail::FloatSet;
using solver_detail::Sc2Candidate;

// Strict upper triangle (j > i) of the soft compatibility, rows [r0, r1), in CSR form; the
// matrix is symmetric with unit diagonal.
struct CsrBlock {
  int r0 = 0, r1 = 0;
  std::vector<int> begin;  // r1 - r0 + 1 offsets
  std::vector<uint16_t> col;  // n <= 20000 (Sc2PcrParams::validate) fits; less memory traffic
  std::vector<float> val;
};

// Row blocks for the parallel build, balanced by upper-triangle pairs.
constexpr int kChunks = 8;

struct Workspace {
  FloatSet fs;
  BitMatrix hard, tight, nearby;
  std::vector<CsrBlock> csr;
  std::vector<float> score, next, partial;
};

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

// Builds the bit rows and the sparse soft matrix (parallel over row blocks). `nearby` keeps only
// its upper triangle (NMS reads it pairwise).
void build_compatibility(Workspace& ws, double d_thre, double nms_radius, int threads) {
  const FloatSet& fs = ws.fs;
  const int n = fs.n;
  ws.hard.resize(n);
  ws.tight.resize(n);
  ws.nearby.resize(n);
  ws.csr.resize(kChunks);
  // Row i has n - 1 - i upper pairs; cut the rows into blocks of about equal pair counts.
  const double total = 0.5 * n * (n - 1.0);
  int row = 0;
  double done = 0;
  for (int c = 0; c < kChunks; ++c) {
    ws.csr[c].r0 = row;
    while (row < n && (c == kChunks - 1 || done < total * (c + 1) / kChunks)) done += n - 1 - row++;
    ws.csr[c].r1 = row;
  }
  const float d = static_cast<float>(d_thre), dt = static_cast<float>(d_thre / 2);
  const float r2 = static_cast<float>(nms_radius * nms_radius);
  const float inv_d2 = 1.f / (d * d);
#pragma omp parallel num_threads(threads)
  {
    std::vector<float> cbuf(fs.padded);
#pragma omp for schedule(dynamic, 1)
    for (int c = 0; c < kChunks; ++c) {
      CsrBlock& blk = ws.csr[c];
      blk.begin.assign(1, 0);
      blk.col.clear();
      blk.val.clear();
      for (int i = blk.r0; i < blk.r1; ++i) {
        uint64_t* h = ws.hard.row(i);
        solver_detail::compat_row(fs, i, d, dt, r2, h, ws.tight.row(i), ws.nearby.row(i), cbuf.data());
        for (int w = i >> 6; w < ws.hard.words; ++w) {
          for (uint64_t bits = h[w]; bits; bits &= bits - 1) {
            const int j = w * 64 + __builtin_ctzll(bits);
            blk.col.push_back(static_cast<uint16_t>(j));
            blk.val.push_back(1.f - cbuf[j] * cbuf[j] * inv_d2);
          }
        }
        blk.begin.push_back(static_cast<int>(blk.col.size()));
      }
    }
  }
  solver_detail::mirror_lower(ws.hard, threads);
  solver_detail::mirror_lower(ws.tight, threads);
}

// Leading eigenvector of the soft compatibility matrix (unit diagonal + symmetric upper CSR)
// into ws.score. One parallel region for all steps: each row block scatters into its own partial
// vector, partials are summed in block order, so the numbers do not depend on the thread count.
void seed_confidence(Workspace& ws, int iterations, int threads) {
  const int n = ws.fs.n;
  ws.score.assign(n, 1.f);
  ws.next.assign(n, 0.f);
  ws.partial.assign(static_cast<size_t>(kChunks) * n, 0.f);
  double normpart[kChunks] = {};
  bool stop = false;
#pragma omp parallel num_threads(threads)
  for (int it = 0; it < iterations && !stop; ++it) {
    const float* x = ws.score.data();
#pragma omp for schedule(dynamic, 1)
    for (int c = 0; c < kChunks; ++c) {
      const CsrBlock& blk = ws.csr[c];
      float* y = ws.partial.data() + static_cast<size_t>(c) * n;
      std::fill(y, y + n, 0.f);
      const uint16_t* col = blk.col.data();
      const float* val = blk.val.data();
      for (int i = blk.r0; i < blk.r1; ++i) {
        const float xi = x[i];
        float s = 0;
        for (int e = blk.begin[i - blk.r0]; e < blk.begin[i - blk.r0 + 1]; ++e) {
          s += val[e] * x[col[e]];
          y[col[e]] += val[e] * xi;
        }
        y[i] += s;
      }
    }
#pragma omp for schedule(static)
    for (int c = 0; c < kChunks; ++c) {
      double nn = 0;
      for (int i = n * c / kChunks; i < n * (c + 1) / kChunks; ++i) {
        float s = x[i];  // the unit diagonal
        for (int k = 0; k < kChunks; ++k) s += ws.partial[static_cast<size_t>(k) * n + i];
        ws.next[i] = s;
        nn += static_cast<double>(s) * s;
      }
      normpart[c] = nn;
    }
#pragma omp single
    {
      double norm = 0;
      for (int c = 0; c < kChunks; ++c) norm += normpart[c];
      const float inv = static_cast<float>(1.0 / (std::sqrt(norm) + 1e-6));
      bool close = true;
      for (int i = 0; i < n; ++i) {
        ws.next[i] *= inv;
        close = close && std::fabs(ws.next[i] - x[i]) <= 1e-8f + 1e-5f * std::fabs(x[i]);
      }
      ws.score.swap(ws.next);
      stop = close;
    }
  }
}

// NMS + top-k seeds, best first.
std::vector<int> pick_seeds(const Workspace& ws, double seed_ratio) {
  const int n = ws.fs.n;
  // i is a local maximum iff no source neighbour within the NMS radius scores higher (the
  // reference's min over (score_i >= score_j) | (dist_ij >= R)); pairs from the upper triangle.
  std::vector<char> is_max(n, 1);
  for (int i = 0; i < n; ++i) {
    const uint64_t* row = ws.nearby.row(i);
    for (int w = i >> 6; w < ws.nearby.words; ++w)
      for (uint64_t bits = row[w]; bits; bits &= bits - 1) {
        const int j = w * 64 + __builtin_ctzll(bits);
        if (ws.score[j] > ws.score[i]) is_max[i] = 0;
        if (ws.score[i] > ws.score[j]) is_max[j] = 0;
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
  std::vector<Sc2Candidate> cand;
  std::vector<int> hist;
  std::vector<int> set1, set2, local;
  std::vector<float> m, v, y;
  std::vector<double> w;
  std::vector<Eigen::Vector3d> s, d;
};

// The hypothesis of one seed; false if its consensus set is too small or degenerate.
bool seed_hypothesis(const Workspace& ws, const CleanSet& set, const std::vector<int>& used, int seed,
                     const Sc2PcrParams& p, SeedScratch& sc, Eigen::Isometry3d& pose) {
  const FloatSet& fs = ws.fs;
  const int m = solver_detail::seed_sc2(ws.hard, ws.tight, seed, sc.cand.data());
  if (m < 3) return false;
  const int k1 = std::min(p.k1, m);
  // Stage 1: the k1 largest SC2 values (ties: lower j, the candidates come in ascending j).
  // Counting selection over the SC2 values (<= the largest one, top); the seed (INT_MAX) is
  // keyed top + 1 so it always ranks first.
  int top = 0;
  for (int a = 0; a < m; ++a)
    if (sc.cand[a].sc2 != std::numeric_limits<int>::max()) top = std::max(top, sc.cand[a].sc2);
  auto key = [&](const Sc2Candidate& c) { return c.sc2 == std::numeric_limits<int>::max() ? top + 1 : c.sc2; };
  sc.hist.assign(top + 2, 0);
  for (int a = 0; a < m; ++a) ++sc.hist[key(sc.cand[a])];
  int tau = top + 1, above = 0;  // `above` values exceed tau; fill up with values == tau
  while (above + sc.hist[tau] < k1) above += sc.hist[tau--];
  int take_eq = k1 - above, filled = 0;
  for (int a = 0; a < m; ++a) {
    const int v = key(sc.cand[a]);
    if (v > tau || (v == tau && take_eq-- > 0)) sc.cand[filled++] = sc.cand[a];
  }
  std::sort(sc.cand.begin(), sc.cand.begin() + k1,
            [](const Sc2Candidate& x, const Sc2Candidate& y) { return x.sc2 != y.sc2 ? x.sc2 > y.sc2 : x.j < y.j; });
  sc.set1.resize(k1);
  for (int a = 0; a < k1; ++a) sc.set1[a] = sc.cand[a].j;
  // Stage 2: rank by the number of hard-compatible members of the set (the reference's
  // local_hard[:1] @ local_hard; every member is compatible with the seed at set1[0]). H is
  // symmetric with unit diagonal, so count each pair once.
  sc.local.assign(k1, 1);
  for (int a = 0; a < k1; ++a) {
    const uint64_t* row = ws.hard.row(sc.set1[a]);
    for (int b = a + 1; b < k1; ++b) {
      const int j = sc.set1[b];
      if ((row[j >> 6] >> (j & 63)) & 1u) {
        ++sc.local[a];
        ++sc.local[b];
      }
    }
  }
  const int k2 = std::min(p.k2, k1);
  sc.set2.resize(k1);
  for (int b = 0; b < k1; ++b) sc.set2[b] = b;
  std::partial_sort(sc.set2.begin(), sc.set2.begin() + k2, sc.set2.end(),
                    [&](int a, int b) { return sc.local[a] != sc.local[b] ? sc.local[a] > sc.local[b] : a < b; });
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
  if (const std::string err = params.validate(); !err.empty()) throw std::invalid_argument("Sc2PcrParams: " + err);
  const auto t0 = std::chrono::steady_clock::now();
  SolverResult res;
  res.num_correspondences = static_cast<int>(src.size());
  thread_local CleanSet tl_set;  // reused: keeps its capacity across calls
  CleanSet& set = tl_set;
  if (std::string why = solver_detail::sanitize(src, dst, set); !why.empty()) {
    res.reason = std::move(why);
    res.time_ms = ms_since(t0);
    return res;
  }
  const std::vector<int> used =
      solver_detail::subsample_indices(static_cast<int>(set.src.size()), params.max_correspondences, params.seed);
  res.num_used = static_cast<int>(used.size());

  // Reused across calls from the same thread: avoids re-faulting megabytes of bit rows.
  // (A reference: inside OpenMP regions the name of a thread_local would mean each worker's own.)
  thread_local Workspace tl_workspace;
  Workspace& ws = tl_workspace;
  ws.fs.build(set, used);
  const double nms_radius = params.nms_radius > 0 ? params.nms_radius : params.d_thre / 2;
  const int threads = solver_detail::thread_count(params.num_threads);
  build_compatibility(ws, params.d_thre, nms_radius, threads);
  seed_confidence(ws, params.power_iterations, threads);
  const std::vector<int> seeds = pick_seeds(ws, params.seed_ratio);

  const int ns = static_cast<int>(seeds.size());
  std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>> poses(ns);
  std::vector<int> fitness(ns, -1);
#pragma omp parallel num_threads(threads)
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
    res.reason =
        best < 0 ? "no seed produced a hypothesis (consensus sets degenerate)" : "no hypothesis with >= 3 inliers";
    res.time_ms = ms_since(t0);
    return res;
  }
  Eigen::Isometry3d pose = poses[best];
  if (params.refine) pose = solver_detail::refine_pose(set, pose, params.inlier_threshold);
  solver_detail::finalize(set, pose, params.inlier_threshold, res);
  res.time_ms = ms_since(t0);
  return res;
}

}  // namespace reloc
