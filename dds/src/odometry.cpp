#include "reloc/dds/odometry.hpp"

#include <Ros2.h>

#include "reloc/io/text_parse.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace reloc::dds {

std::string OdometryModel::validate() const {
  for (double v : {sigma_t_per_m, sigma_r_per_m, sigma_r_per_rad, min_sigma_t, min_sigma_r})
    if (!(v >= 0) || !std::isfinite(v)) return "odometry sigmas must be finite and >= 0";
  if (!(min_sigma_t > 0) || !(min_sigma_r > 0)) return "the odometry sigma floors must be > 0";
  if (!(max_age_s > 0)) return "odometry max age must be > 0";
  if (!T_base_lidar.matrix().allFinite()) return "the LiDAR-in-base extrinsic must be finite";
  return {};
}

Eigen::Isometry3d parse_extrinsic(const std::string& text) {
  std::vector<double> v;
  std::stringstream ss(text);
  std::string tok;
  while (std::getline(ss, tok, ',')) {
    double x = NAN;
    try {
      x = parse_double(tok, "extrinsic", 0, "a coordinate");
    } catch (const IoError&) {
    }
    if (!std::isfinite(x)) throw std::invalid_argument("extrinsic '" + text + "': '" + tok + "' is not a number");
    v.push_back(x);
  }
  if (v.size() != 6) throw std::invalid_argument("extrinsic '" + text + "': give x,y,z,roll,pitch,yaw (m, rad)");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(v[5], Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(v[4], Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(v[3], Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  return T;
}

Matrix6d odometry_step_covariance(const OdometryModel& m, const Eigen::Isometry3d& T_prev_curr) {
  const double d = T_prev_curr.translation().norm();
  const double a = Eigen::AngleAxisd(T_prev_curr.linear()).angle();
  const double st = std::max(m.min_sigma_t, m.sigma_t_per_m * d);
  const double sr = std::max(m.min_sigma_r, m.sigma_r_per_m * d + m.sigma_r_per_rad * a);
  Vector6d diag;
  diag << sr * sr, sr * sr, sr * sr, st * st, st * st, st * st;
  return diag.asDiagonal();
}

std::optional<Eigen::Isometry3d> odometry_pose(const nav_msgs::msg::dds_::Odometry_& m) {
  const auto& p = m.pose().pose().position();
  const auto& q = m.pose().pose().orientation();
  const Eigen::Quaterniond quat(q.w(), q.x(), q.y(), q.z());
  if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z()) || !quat.coeffs().allFinite() ||
      std::abs(quat.norm() - 1.0) > 1e-3)
    return std::nullopt;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = quat.normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(p.x(), p.y(), p.z());
  return T;
}

OdometryFollower::OdometryFollower(OdometryModel model) : model_(std::move(model)) {
  if (const std::string bad = model_.validate(); !bad.empty()) throw std::invalid_argument("odometry: " + bad);
}

bool OdometryFollower::add(const nav_msgs::msg::dds_::Odometry_& m, Clock::time_point arrival) {
  const auto T = odometry_pose(m);
  if (!T) {
    ++messages_;
    ++refused_;
    return false;
  }
  add(*T, arrival);
  return true;
}

void OdometryFollower::add(const Eigen::Isometry3d& T_odom_base, Clock::time_point arrival) {
  ++messages_;
  std::lock_guard<std::mutex> lock(mutex_);
  latest_ = std::make_pair(T_odom_base, arrival);
}

std::optional<OdometryStep> OdometryFollower::motion_since_last_scan(Clock::time_point now) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!latest_ || now - latest_->second > std::chrono::duration<double>(model_.max_age_s)) {
    at_last_scan_.reset();  // stale: the next scan measures from a fresh message
    return std::nullopt;
  }
  const Eigen::Isometry3d T_odom_base = latest_->first;
  std::optional<OdometryStep> out;
  if (at_last_scan_) {
    const Eigen::Isometry3d& X = model_.T_base_lidar;
    OdometryStep step;
    step.T_prev_curr = X.inverse() * at_last_scan_->inverse() * T_odom_base * X;
    step.covariance = odometry_step_covariance(model_, step.T_prev_curr);
    out = step;
  }
  at_last_scan_ = T_odom_base;
  return out;
}

}  // namespace reloc::dds
