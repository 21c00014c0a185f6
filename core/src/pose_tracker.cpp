// Error-state Kalman filter on SE(3) for one robot's track (see pose_tracker.hpp).
#include "reloc/core/pose_tracker.hpp"

#include <stdexcept>

namespace reloc {
namespace {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

Eigen::Matrix3d so3_exp(const Eigen::Vector3d& w) {
  const double angle = w.norm();
  if (angle < 1e-12) return Eigen::Matrix3d::Identity() + skew(w);
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

Eigen::Vector3d so3_log(const Eigen::Matrix3d& r) {
  const Eigen::AngleAxisd aa(r);
  return aa.angle() * aa.axis();
}

bool finite(const Matrix6d& m) { return m.allFinite(); }

}  // namespace

const char* track_state_name(TrackState state) {
  switch (state) {
    case TrackState::kNone: return "none";
    case TrackState::kGlobal: return "global";
    case TrackState::kTracking: return "tracking";
    case TrackState::kLost: return "lost";
  }
  return "unknown";
}

std::string TrackerParams::validate() const {
  if (!(measurement_scale > 0)) return "measurement_scale must be > 0";
  if (!(min_sigma_t >= 0) || !(min_sigma_r >= 0)) return "min_sigma_t and min_sigma_r must be >= 0";
  if (!(gate_chi2 > 0)) return "gate_chi2 must be > 0";
  if (max_rejections < 1) return "max_rejections must be >= 1";
  if (!(process_sigma_t >= 0) || !(process_sigma_r >= 0)) return "process_sigma_t and process_sigma_r must be >= 0";
  return {};
}

Vector6d pose_difference(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  Vector6d d;
  d.head<3>() = so3_log(a.linear().transpose() * b.linear());
  d.tail<3>() = a.linear().transpose() * (b.translation() - a.translation());
  return d;
}

Eigen::Isometry3d pose_plus(const Eigen::Isometry3d& a, const Vector6d& delta) {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = a.linear() * so3_exp(delta.head<3>());
  out.translation() = a.translation() + a.linear() * delta.tail<3>();
  return out;
}

double pose_nees(const Eigen::Isometry3d& truth, const Eigen::Isometry3d& estimate, const Matrix6d& covariance) {
  const Vector6d e = pose_difference(estimate, truth);
  return e.dot(covariance.ldlt().solve(e));
}

PoseTracker::PoseTracker(const TrackerParams& params) : params_(params) {
  const std::string err = params_.validate();
  if (!err.empty()) throw std::invalid_argument("TrackerParams: " + err);
}

Matrix6d PoseTracker::measurement_covariance(const Matrix6d& solver_covariance) const {
  Matrix6d c = finite(solver_covariance) ? Matrix6d(params_.measurement_scale * solver_covariance) : Matrix6d::Zero();
  c = 0.5 * (c + c.transpose());
  for (int i = 0; i < 6; ++i) {
    const double floor = i < 3 ? params_.min_sigma_r * params_.min_sigma_r : params_.min_sigma_t * params_.min_sigma_t;
    if (c(i, i) < floor) c(i, i) = floor;  // raising a diagonal entry keeps the matrix PSD
  }
  return c;
}

TrackUpdate PoseTracker::start_from(const ScanPose& scan, TrackState state) {
  has_track_ = true;
  rejections_ = 0;
  T_world_lidar_ = scan.T_world_lidar;
  covariance_ = measurement_covariance(scan.covariance);
  TrackUpdate u;
  u.state = state;
  u.T_world_lidar = T_world_lidar_;
  u.covariance = covariance_;
  u.scan_used = true;
  return u;
}

TrackUpdate PoseTracker::update(const std::optional<OdometryStep>& odometry, const std::optional<ScanPose>& scan) {
  if (!odometry || !has_track_) {
    // No motion to predict with: the scan alone answers, exactly as without a tracker.
    has_track_ = false;
    rejections_ = 0;
    if (!scan) return {};
    return start_from(*scan, TrackState::kGlobal);
  }
  // Predict: T = T·U; the error [w; v] maps through U^-1's adjoint, then the odometry's noise adds.
  const Eigen::Matrix3d r_u = odometry->T_prev_curr.linear();
  const Eigen::Vector3d t_u = odometry->T_prev_curr.translation();
  Matrix6d a = Matrix6d::Zero();
  a.block<3, 3>(0, 0) = r_u.transpose();
  a.block<3, 3>(3, 0) = -r_u.transpose() * skew(t_u);
  a.block<3, 3>(3, 3) = r_u.transpose();
  Matrix6d q = finite(odometry->covariance) ? odometry->covariance : Matrix6d::Zero();
  for (int i = 0; i < 6; ++i)
    q(i, i) += i < 3 ? params_.process_sigma_r * params_.process_sigma_r : params_.process_sigma_t * params_.process_sigma_t;
  T_world_lidar_ = T_world_lidar_ * odometry->T_prev_curr;
  covariance_ = a * covariance_ * a.transpose() + q;
  covariance_ = 0.5 * (covariance_ + covariance_.transpose());

  TrackUpdate u;
  u.state = TrackState::kTracking;
  if (scan) {
    const Matrix6d r = measurement_covariance(scan->covariance);
    const Vector6d y = pose_difference(T_world_lidar_, scan->T_world_lidar);
    const Matrix6d s = covariance_ + r;
    const Eigen::LDLT<Matrix6d> s_ldlt(s);
    u.mahalanobis2 = y.dot(s_ldlt.solve(y));
    if (u.mahalanobis2 <= params_.gate_chi2) {
      const Matrix6d k = s_ldlt.solve(covariance_).transpose();  // P S^-1 (P, S symmetric)
      T_world_lidar_ = pose_plus(T_world_lidar_, k * y);
      const Matrix6d i_k = Matrix6d::Identity() - k;
      covariance_ = i_k * covariance_ * i_k.transpose() + k * r * k.transpose();  // Joseph form
      covariance_ = 0.5 * (covariance_ + covariance_.transpose());
      rejections_ = 0;
      u.scan_used = true;
    } else {
      u.scan_rejected = true;
      if (++rejections_ >= params_.max_rejections) {
        // The scans keep disagreeing with the track: drop it; the next scan starts a new one.
        has_track_ = false;
        rejections_ = 0;
        u.state = TrackState::kLost;
        u.T_world_lidar = scan->T_world_lidar;
        u.covariance = r;
        u.rejections = params_.max_rejections;
        return u;
      }
    }
  }
  u.T_world_lidar = T_world_lidar_;
  u.covariance = covariance_;
  u.rejections = rejections_;
  return u;
}

}  // namespace reloc
