// Shared solver pieces: parameter validation, input sanitation, the subsampling rule, Kabsch,
// post-refinement, final evaluation on all inputs and the Gauss-Newton pose covariance.
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include "solver_internal.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace reloc {
namespace {

bool finite_pos(double v) { return std::isfinite(v) && v > 0; }

std::string field_error(const char* field, const std::string& rule, double value) {
  std::ostringstream os;
  os << field << " must be " << rule << " (got " << value << ")";
  return os.str();
}

}  // namespace

std::string Sc2PcrParams::validate() const {
  if (!finite_pos(d_thre)) return field_error("d_thre", "finite and > 0", d_thre);
  if (power_iterations < 1 || power_iterations > 1000)
    return field_error("power_iterations", "in [1, 1000]", power_iterations);
  if (!(seed_ratio > 0 && seed_ratio <= 1)) return field_error("seed_ratio", "in (0, 1]", seed_ratio);
  if (k1 < 3) return field_error("k1", ">= 3", k1);
  if (k2 < 3 || k2 > k1) return field_error("k2", "in [3, k1]", k2);
  if (!finite_pos(inlier_threshold)) return field_error("inlier_threshold", "finite and > 0", inlier_threshold);
  // The compatibility bit matrices grow as N^2; 20000 is ~150 MB of bits.
  if (max_correspondences < 3 || max_correspondences > 20000)
    return field_error("max_correspondences", "in [3, 20000]", max_correspondences);
  if (!std::isfinite(nms_radius) || nms_radius < 0) return field_error("nms_radius", "finite and >= 0", nms_radius);
  if (num_threads < 0) return field_error("num_threads", ">= 0", num_threads);
  return {};
}

std::string RansacParams::validate() const {
  if (!finite_pos(inlier_threshold)) return field_error("inlier_threshold", "finite and > 0", inlier_threshold);
  if (max_iterations < 1) return field_error("max_iterations", ">= 1", max_iterations);
  if (!(confidence > 0 && confidence < 1)) return field_error("confidence", "in (0, 1)", confidence);
  if (!std::isfinite(time_budget_ms) || time_budget_ms < 0)
    return field_error("time_budget_ms", "finite and >= 0", time_budget_ms);
  if (num_threads < 0) return field_error("num_threads", ">= 0", num_threads);
  return {};
}

std::vector<int> select_by_prior(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                                 const PosePrior& prior) {
  const std::size_t n = std::min(src.size(), dst.size());
  std::vector<int> kept, all(n);
  for (std::size_t i = 0; i < n; ++i) {
    all[i] = static_cast<int>(i);
    const double radius = prior.min_radius + prior.k * (prior.sigma_t + prior.sigma_r * src[i].norm());
    if ((prior.T_world_lidar * src[i] - dst[i]).norm() <= radius) kept.push_back(static_cast<int>(i));
  }
  return static_cast<int>(kept.size()) >= prior.min_kept ? kept : all;
}

bool weighted_kabsch(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                     const std::vector<int>& idx, const std::vector<double>* weights, Eigen::Isometry3d& out) {
  // idx empty = all points; weights (optional) has one entry per used point.
  if (src.size() != dst.size()) return false;
  const size_t m = idx.empty() ? src.size() : idx.size();
  if (m < 3 || (weights && weights->size() != m)) return false;
  std::vector<Eigen::Vector3d> s(m), d(m);
  for (size_t k = 0; k < m; ++k) {
    const int i = idx.empty() ? static_cast<int>(k) : idx[k];
    if (i < 0 || static_cast<size_t>(i) >= src.size()) return false;
    s[k] = src[i];
    d[k] = dst[i];
    if (!s[k].allFinite() || !d[k].allFinite()) return false;
    if (weights && !(std::isfinite((*weights)[k]) && (*weights)[k] >= 0)) return false;
  }
  return solver_detail::kabsch(s.data(), d.data(), weights ? weights->data() : nullptr, static_cast<int>(m), out);
}

namespace solver_detail {

int thread_count(int requested) {
  if (requested > 0) return requested;
#ifdef _OPENMP
  return std::max(1, omp_get_max_threads());
#else
  return 1;
#endif
}

std::string sanitize(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst, CleanSet& out) {
  // clear(), not reassignment: a reused CleanSet keeps its capacity (no page faults per call).
  out.src.clear();
  out.dst.clear();
  out.orig.clear();
  out.input_size = static_cast<int>(src.size());
  if (src.size() != dst.size()) {
    std::ostringstream os;
    os << "size mismatch: " << src.size() << " source vs " << dst.size() << " target points";
    return os.str();
  }
  out.src.reserve(src.size());
  out.dst.reserve(src.size());
  out.orig.reserve(src.size());
  for (size_t i = 0; i < src.size(); ++i) {
    if (!src[i].allFinite() || !dst[i].allFinite()) continue;
    out.src.push_back(src[i]);
    out.dst.push_back(dst[i]);
    out.orig.push_back(static_cast<int>(i));
  }
  if (out.src.size() < 3) {
    std::ostringstream os;
    os << "fewer than 3 finite correspondences (" << out.src.size() << " of " << src.size() << ")";
    return os.str();
  }
  // A rigid pose needs non-collinear points on both sides; check the spread of each cloud.
  for (int side = 0; side < 2; ++side) {
    const auto& pts = side == 0 ? out.src : out.dst;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& p : pts) mean += p;
    mean /= static_cast<double>(pts.size());
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (const auto& p : pts) scatter += (p - mean) * (p - mean).transpose();
    scatter /= static_cast<double>(pts.size());
    const Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter,
                                                                              Eigen::EigenvaluesOnly)
                                   .eigenvalues();  // ascending
    const char* name = side == 0 ? "source" : "target";
    if (ev(2) <= 1e-12) return std::string("degenerate input: all ") + name + " points coincide";
    if (ev(1) <= 1e-10 * ev(2)) return std::string("degenerate input: all ") + name + " points are collinear";
  }
  return {};
}

std::vector<int> subsample_indices(int n, int max_n, unsigned seed) {
  std::vector<int> idx(static_cast<size_t>(std::max(n, 0)));
  std::iota(idx.begin(), idx.end(), 0);
  if (n <= max_n) return idx;
  SplitMix64 rng(0x5C2F00D5ull ^ (static_cast<uint64_t>(seed) << 32));
  for (int i = 0; i < max_n; ++i) {
    const int j = i + static_cast<int>(rng.below(static_cast<uint32_t>(n - i)));
    std::swap(idx[i], idx[j]);
  }
  idx.resize(max_n);
  std::sort(idx.begin(), idx.end());
  return idx;
}

void FloatSet::build(const CleanSet& set, const std::vector<int>& idx) {
  n = static_cast<int>(idx.size());
  padded = std::max(64, (n + 63) / 64 * 64);
  cp.setZero();
  cq.setZero();
  for (int i : idx) {
    cp += set.src[i];
    cq += set.dst[i];
  }
  if (n > 0) {
    cp /= n;
    cq /= n;
  }
  for (auto* v : {&px, &py, &pz, &qx, &qy, &qz}) v->assign(padded, 0.f);
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d p = set.src[idx[k]] - cp, q = set.dst[idx[k]] - cq;
    px[k] = static_cast<float>(p.x());
    py[k] = static_cast<float>(p.y());
    pz[k] = static_cast<float>(p.z());
    qx[k] = static_cast<float>(q.x());
    qy[k] = static_cast<float>(q.y());
    qz[k] = static_cast<float>(q.z());
  }
}

// Cloned for AVX-512 (16 residuals per step) where the CPU has it; the baseline is SSE2.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
__attribute__((target_clones("avx512f", "default")))
#endif
int count_inliers(const FloatSet& fs, const Eigen::Isometry3d& pose, double thr) {
  // In the centred frames: q - cq = R (p - cp) + (R cp + t - cq).
  const Eigen::Matrix3f r = pose.linear().cast<float>();
  const Eigen::Vector3f t = (pose.linear() * fs.cp + pose.translation() - fs.cq).cast<float>();
  const float thr2 = static_cast<float>(thr * thr);
  const float *px = fs.px.data(), *py = fs.py.data(), *pz = fs.pz.data();
  const float *qx = fs.qx.data(), *qy = fs.qy.data(), *qz = fs.qz.data();
  int count = 0;
  for (int k = 0; k < fs.n; ++k) {  // plain loop: GCC vectorises it
    const float ex = r(0, 0) * px[k] + r(0, 1) * py[k] + r(0, 2) * pz[k] + t.x() - qx[k];
    const float ey = r(1, 0) * px[k] + r(1, 1) * py[k] + r(1, 2) * pz[k] + t.y() - qy[k];
    const float ez = r(2, 0) * px[k] + r(2, 1) * py[k] + r(2, 2) * pz[k] + t.z() - qz[k];
    count += (ex * ex + ey * ey + ez * ez < thr2) ? 1 : 0;
  }
  return count;
}

bool kabsch(const Eigen::Vector3d* src, const Eigen::Vector3d* dst, const double* w, int m, Eigen::Isometry3d& out) {
  if (m < 3) return false;
  double wsum = 0;
  Eigen::Vector3d cs = Eigen::Vector3d::Zero(), cd = Eigen::Vector3d::Zero();
  for (int k = 0; k < m; ++k) {
    const double wk = w ? w[k] : 1.0;
    wsum += wk;
    cs += wk * src[k];
    cd += wk * dst[k];
  }
  if (!(wsum > 0) || !std::isfinite(wsum)) return false;
  cs /= wsum;
  cd /= wsum;
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (int k = 0; k < m; ++k) h += (w ? w[k] : 1.0) * (src[k] - cs) * (dst[k] - cd).transpose();
  h /= wsum;
  if (!h.allFinite()) return false;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d sv = svd.singularValues();
  // Rank < 2 (coincident or collinear points): the rotation about the line is undetermined.
  if (sv(0) <= 1e-14 || sv(1) <= 1e-9 * sv(0)) return false;
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0 : 1.0;
  const Eigen::Matrix3d r = svd.matrixV() * d * svd.matrixU().transpose();
  out = Eigen::Isometry3d::Identity();
  out.linear() = r;
  out.translation() = cd - r * cs;
  return true;
}

Eigen::Isometry3d refine_pose(const CleanSet& set, const Eigen::Isometry3d& init, double thr, int max_iterations) {
  Eigen::Isometry3d pose = init;
  // Per-thread scratch reused across calls (the caller's thread; never inside a parallel region).
  thread_local std::vector<Eigen::Vector3d> s, d;
  thread_local std::vector<double> w;
  s.reserve(set.src.size());
  d.reserve(set.src.size());
  w.reserve(set.src.size());
  size_t previous = 0;
  for (int it = 0; it < max_iterations; ++it) {
    s.clear();
    d.clear();
    w.clear();
    for (size_t k = 0; k < set.src.size(); ++k) {
      const double r = (pose * set.src[k] - set.dst[k]).norm();
      if (r >= thr) continue;
      s.push_back(set.src[k]);
      d.push_back(set.dst[k]);
      w.push_back(1.0 / (1.0 + (r / thr) * (r / thr)));  // Cauchy-like down-weighting
    }
    if (s.size() == previous || s.size() < 3) break;  // converged (or nothing to fit)
    previous = s.size();
    Eigen::Isometry3d next;
    if (!kabsch(s.data(), d.data(), w.data(), static_cast<int>(s.size()), next)) break;
    pose = next;
  }
  return pose;
}

bool pose_covariance(const CleanSet& set, const std::vector<int>& idx, const Eigen::Isometry3d& pose,
                     Eigen::Matrix<double, 6, 6>& cov) {
  const int n = static_cast<int>(idx.size());
  if (n < 3) return false;
  const Eigen::Matrix3d r = pose.linear();
  Eigen::Matrix<double, 6, 6> jtj = Eigen::Matrix<double, 6, 6>::Zero();
  double r2 = 0;
  for (int k : idx) {
    const Eigen::Vector3d& p = set.src[k];
    r2 += (pose * p - set.dst[k]).squaredNorm();
    Eigen::Matrix3d skew;
    skew << 0, -p.z(), p.y(), p.z(), 0, -p.x(), -p.y(), p.x(), 0;
    Eigen::Matrix<double, 3, 6> j;  // d r / d [w; v] of T·exp([w; v]) p - q at 0
    j.leftCols<3>() = -r * skew;
    j.rightCols<3>() = r;
    jtj.noalias() += j.transpose() * j;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(jtj);
  const auto& ev = es.eigenvalues();  // ascending
  if (!(ev(5) > 0) || ev(0) <= 1e-10 * ev(5)) return false;
  const double sigma2 = r2 / (3.0 * n - 6.0);
  cov = sigma2 * es.eigenvectors() * ev.cwiseInverse().asDiagonal() * es.eigenvectors().transpose();
  cov = 0.5 * (cov + cov.transpose()).eval();
  return true;
}

void finalize(const CleanSet& set, const Eigen::Isometry3d& pose, double thr, SolverResult& res) {
  res.T_world_lidar = pose;
  res.inliers.clear();
  res.num_correspondences = set.input_size;
  std::vector<int> local;
  double rsum = 0;
  for (size_t k = 0; k < set.src.size(); ++k) {
    const double r = (pose * set.src[k] - set.dst[k]).norm();
    if (r >= thr) continue;
    local.push_back(static_cast<int>(k));
    res.inliers.push_back(set.orig[k]);
    rsum += r;
  }
  res.num_inliers = static_cast<int>(local.size());
  res.inlier_ratio = set.input_size > 0 ? static_cast<double>(res.num_inliers) / set.input_size : 0;
  res.mean_residual = res.num_inliers > 0 ? rsum / res.num_inliers : 0;
  res.covariance.setZero();
  if (res.num_inliers < 3) {
    res.valid = false;
    res.reason = "only " + std::to_string(res.num_inliers) + " inliers for the best pose (need >= 3)";
    return;
  }
  if (!pose_covariance(set, local, pose, res.covariance)) {
    res.valid = false;
    res.reason = "degenerate inlier geometry (collinear or coincident inliers)";
    return;
  }
  res.valid = true;
  res.reason.clear();
}

}  // namespace solver_detail
}  // namespace reloc
