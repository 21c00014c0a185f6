#include "reloc/core/geometry.hpp"

#include <algorithm>
#include <cmath>

namespace reloc {

Eigen::Vector3d quat_to_log(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0) q.coeffs() *= -1.0;
  const Eigen::Vector3d v = q.vec();
  const double n = v.norm();
  if (n < 1e-12) return Eigen::Vector3d::Zero();
  return v / n * std::acos(std::clamp(q.w(), -1.0, 1.0));
}

Eigen::Quaterniond log_to_quat(const Eigen::Vector3d& logq) {
  const double n = logq.norm();
  if (n < 1e-12) return Eigen::Quaterniond::Identity();
  const Eigen::Vector3d v = logq / n * std::sin(n);
  return Eigen::Quaterniond(std::cos(n), v.x(), v.y(), v.z());
}

Pose make_pose(const Eigen::Quaterniond& q, const Eigen::Vector3d& t) {
  Pose p = Pose::Identity();
  p.linear() = q.normalized().toRotationMatrix();
  p.translation() = t;
  return p;
}

Pose pose_from_kitti_row(const double r[12]) {
  Pose p = Pose::Identity();
  Eigen::Matrix3d m;
  m << r[0], r[1], r[2], r[4], r[5], r[6], r[8], r[9], r[10];
  // Re-orthonormalise: text files carry ~1e-9 rounding that would otherwise accumulate.
  p.linear() = Eigen::Quaterniond(m).normalized().toRotationMatrix();
  p.translation() << r[3], r[7], r[11];
  return p;
}

void pose_to_kitti_row(const Pose& pose, double r[12]) {
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r[i * 4 + j] = pose.linear()(i, j);
    r[i * 4 + 3] = pose.translation()(i);
  }
}

Eigen::Matrix3d rotation_from_rpy(double roll, double pitch, double yaw) {
  return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

double translation_error(const Pose& gt, const Pose& est) { return (gt.translation() - est.translation()).norm(); }

double rotation_error_deg(const Pose& gt, const Pose& est) {
  const Eigen::Quaterniond a(gt.linear()), b(est.linear());
  const double d = std::clamp(std::abs(a.normalized().dot(b.normalized())), 0.0, 1.0);
  return 2.0 * std::acos(d) * 180.0 / M_PI;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const std::size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + m, v.end());
  const double hi = v[m];
  if (v.size() % 2 == 1) return hi;
  const double lo = *std::max_element(v.begin(), v.begin() + m);
  return 0.5 * (lo + hi);
}

ErrorSummary summarize_errors(const std::vector<double>& t, const std::vector<double>& r) {
  ErrorSummary s;
  s.count = static_cast<int>(t.size());
  if (t.empty()) return s;
  for (double x : t) s.mean_t += x;
  for (double x : r) s.mean_r += x;
  s.mean_t /= t.size();
  s.mean_r /= r.empty() ? 1 : r.size();
  s.median_t = median(t);
  s.median_r = median(r);
  return s;
}

double recall_at(const std::vector<double>& t, const std::vector<double>& r, double t_max, double r_max, int total) {
  const std::size_t n = total >= 0 ? static_cast<std::size_t>(total) : t.size();
  if (n == 0) return 0.0;
  std::size_t hits = 0;
  for (std::size_t i = 0; i < t.size() && i < r.size(); ++i)
    if (t[i] <= t_max && r[i] <= r_max) ++hits;
  return static_cast<double>(hits) / n;
}

}  // namespace reloc
