// Error-state Kalman filter on SE(3) for one robot's track (see pose_tracker.hpp).
#include "reloc/core/pose_tracker.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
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

// How an error [w; v] in the frame before a motion T reads in the frame after it (T^-1's adjoint).
Matrix6d motion_adjoint(const Eigen::Isometry3d& T) {
  const Eigen::Matrix3d r = T.linear();
  Matrix6d a = Matrix6d::Zero();
  a.block<3, 3>(0, 0) = r.transpose();
  a.block<3, 3>(3, 0) = -r.transpose() * skew(T.translation());
  a.block<3, 3>(3, 3) = r.transpose();
  return a;
}

Matrix6d symmetric(const Matrix6d& m) { return 0.5 * (m + m.transpose()); }

// The nearest matrix with eigenvalues >= a tiny floor: rounding in the consider update must not
// report a covariance that gives a negative NEES.
Matrix6d positive(const Matrix6d& m) {
  const Eigen::SelfAdjointEigenSolver<Matrix6d> es(symmetric(m));
  const Vector6d lambda = es.eigenvalues().cwiseMax(1e-12);
  return es.eigenvectors() * lambda.asDiagonal() * es.eigenvectors().transpose();
}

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
  if (!(prior_radius >= 0) || !(prior_sigmas >= 0)) return "prior_radius and prior_sigmas must be >= 0";
  if (relocalize_after < 1) return "relocalize_after must be >= 1";
  if (lost_after < relocalize_after) return "lost_after must be >= relocalize_after";
  if (!(relocalize_independence >= 0 && relocalize_independence <= 1))
    return "relocalize_independence must be in [0, 1]";
  if (!(process_sigma_t >= 0) || !(process_sigma_r >= 0)) return "process_sigma_t and process_sigma_r must be >= 0";
  if (!(bias_scale >= 0)) return "bias_scale must be >= 0";
  if (!(bias_length_m > 0)) return "bias_length_m must be > 0";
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

OdometryStep compose_odometry(const OdometryStep& first, const OdometryStep& then) {
  // T = T_1·T_2; the first's error [w; v] maps through T_2^-1's adjoint, then the second's adds.
  const Matrix6d a = motion_adjoint(then.T_prev_curr);
  OdometryStep out;
  out.T_prev_curr = first.T_prev_curr * then.T_prev_curr;
  out.covariance = a * first.covariance * a.transpose() + then.covariance;
  out.covariance = 0.5 * (out.covariance + out.covariance.transpose());
  return out;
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
  has_candidate_ = false;
  rejections_ = 0;
  T_world_lidar_ = scan.T_world_lidar;
  covariance_ = measurement_covariance(scan.covariance);
  consider_restart(covariance_, covariance_);
  TrackUpdate u;
  u.state = state;
  u.T_world_lidar = T_world_lidar_;
  u.covariance = reported_covariance_;
  u.scan_used = true;
  return u;
}

void PoseTracker::set_pose(const ScanPose& pose) {
  has_track_ = true;
  has_candidate_ = false;
  rejections_ = 0;
  T_world_lidar_ = pose.T_world_lidar;
  covariance_ = pose.covariance;
  reported_covariance_ = pose.covariance;  // the robot's own: no scan bias in it
  bias_valid_ = false;
}

void PoseTracker::consider_restart(const Matrix6d& white, const Matrix6d& r) {
  if (params_.bias_scale <= 0) {
    reported_covariance_ = covariance_;
    return;
  }
  // The track's error is the scan's: e = -(v + b), so P = white + B and E[e b^T] = -B.
  bias_covariance_ = params_.bias_scale * r;
  reported_covariance_ = symmetric(white + bias_covariance_);
  bias_cross_ = -bias_covariance_;
  bias_valid_ = true;
}

void PoseTracker::consider_fused(const Matrix6d& k, const Matrix6d& r) {
  if (params_.bias_scale <= 0) {
    reported_covariance_ = covariance_;
    return;
  }
  const Matrix6d b = params_.bias_scale * r;
  // This scan's bias b = L_b L_prev^-1 (the earlier bias, carried and decayed) + fresh noise: its
  // cross-covariance with the track's error follows by the same map (keeps [e; b] jointly PSD).
  Matrix6d cross = Matrix6d::Zero();
  if (bias_valid_) {
    const Eigen::LLT<Matrix6d> prev(bias_covariance_), now(b);
    if (prev.info() == Eigen::Success && now.info() == Eigen::Success) {
      const Matrix6d l_prev_inv_t = prev.matrixL().solve(Matrix6d::Identity()).transpose();
      cross = bias_cross_ * l_prev_inv_t * Matrix6d(now.matrixL()).transpose();
    }
  }
  // e+ = (I - K) e- - K v - K b.
  const Matrix6d i_k = Matrix6d::Identity() - k;
  const Matrix6d p = i_k * reported_covariance_ * i_k.transpose() + k * (r + b) * k.transpose() -
                     i_k * cross * k.transpose() - k * cross.transpose() * i_k.transpose();
  reported_covariance_ = positive(p);
  bias_cross_ = i_k * cross - k * b;
  bias_covariance_ = b;
  bias_valid_ = true;
}

void PoseTracker::predict(const std::optional<OdometryStep>& odometry) {
  if (!odometry || !has_track_) {
    // No motion to predict with: the scan alone answers, exactly as without a tracker.
    reset();
    return;
  }
  Matrix6d q = finite(odometry->covariance) ? odometry->covariance : Matrix6d::Zero();
  for (int i = 0; i < 6; ++i)
    q(i, i) +=
        i < 3 ? params_.process_sigma_r * params_.process_sigma_r : params_.process_sigma_t * params_.process_sigma_t;
  const OdometryStep moved = compose_odometry({T_world_lidar_, covariance_}, {odometry->T_prev_curr, q});
  T_world_lidar_ = moved.T_prev_curr;
  covariance_ = moved.covariance;
  if (params_.bias_scale > 0) {
    const Matrix6d a = motion_adjoint(odometry->T_prev_curr);
    reported_covariance_ = symmetric(a * reported_covariance_ * a.transpose() + q);
    const double decay = std::exp(-odometry->T_prev_curr.translation().norm() / params_.bias_length_m);
    bias_cross_ = decay * a * bias_cross_ * a.transpose();
    bias_covariance_ = symmetric(a * bias_covariance_ * a.transpose());
  } else {
    reported_covariance_ = covariance_;
  }
  if (has_candidate_) {
    const OdometryStep c =
        compose_odometry({candidate_T_world_lidar_, candidate_covariance_}, {odometry->T_prev_curr, q});
    candidate_T_world_lidar_ = c.T_prev_curr;
    candidate_covariance_ = c.covariance;
  }
}

std::optional<PosePrior> PoseTracker::prior() const {
  if (!has_track_) return std::nullopt;
  PosePrior p;
  p.T_world_lidar = T_world_lidar_;
  p.sigma_t = std::sqrt(covariance_.block<3, 3>(3, 3).eigenvalues().real().maxCoeff());
  p.sigma_r = std::sqrt(covariance_.block<3, 3>(0, 0).eigenvalues().real().maxCoeff());
  p.min_radius = params_.prior_radius;
  p.k = params_.prior_sigmas;
  return p;
}

namespace {

// Kalman update of (pose, covariance) by a scan pose with covariance r; false (nothing changed) when
// the innovation fails the gate. mahalanobis2: the innovation's squared distance; gain: K.
bool gated_update(Eigen::Isometry3d& pose, Matrix6d& covariance, const Eigen::Isometry3d& measured, const Matrix6d& r,
                  double gate_chi2, double* mahalanobis2, Matrix6d* gain = nullptr) {
  const Vector6d y = pose_difference(pose, measured);
  const Eigen::LDLT<Matrix6d> s_ldlt(covariance + r);
  const double d2 = y.dot(s_ldlt.solve(y));
  if (mahalanobis2) *mahalanobis2 = d2;
  if (!(d2 <= gate_chi2)) return false;
  const Matrix6d k = s_ldlt.solve(covariance).transpose();  // P S^-1 (P, S symmetric)
  if (gain) *gain = k;
  pose = pose_plus(pose, k * y);
  const Matrix6d i_k = Matrix6d::Identity() - k;
  covariance = i_k * covariance * i_k.transpose() + k * r * k.transpose();  // Joseph form
  covariance = 0.5 * (covariance + covariance.transpose());
  return true;
}

}  // namespace

void PoseTracker::update_candidate(const ScanPose& scan, const Matrix6d& r) {
  if (has_candidate_ && gated_update(candidate_T_world_lidar_, candidate_covariance_, scan.T_world_lidar, r,
                                     params_.gate_chi2, nullptr)) {
    ++candidate_support_;
    return;
  }
  has_candidate_ = true;
  candidate_support_ = 1;
  candidate_T_world_lidar_ = scan.T_world_lidar;
  candidate_covariance_ = r;
}

TrackUpdate PoseTracker::correct(const std::optional<ScanPose>& scan) {
  if (!has_track_) {
    if (!scan) return {};
    return start_from(*scan, TrackState::kGlobal);
  }
  TrackUpdate u;
  u.state = TrackState::kTracking;
  if (scan) {
    const Matrix6d r = measurement_covariance(scan->covariance);
    Matrix6d k;
    if (gated_update(T_world_lidar_, covariance_, scan->T_world_lidar, r, params_.gate_chi2, &u.mahalanobis2, &k)) {
      consider_fused(k, r);
      rejections_ = 0;
      has_candidate_ = false;
      u.scan_used = true;
    } else {
      u.scan_rejected = true;
      ++rejections_;
      update_candidate(*scan, r);
      if (candidate_support_ >= params_.relocalize_after) {
        // The rejected scans agree with each other, not with the track: they replace it.
        T_world_lidar_ = candidate_T_world_lidar_;
        covariance_ = candidate_covariance_ *
                      std::pow(static_cast<double>(candidate_support_), 1.0 - params_.relocalize_independence);
        consider_restart(covariance_, r);
        has_candidate_ = false;
        rejections_ = 0;
        u.state = TrackState::kGlobal;
        u.relocalized = true;
      } else if (rejections_ >= params_.lost_after) {
        // Nothing agrees with anything: drop the track; the next scan starts a new one.
        reset();
        u.state = TrackState::kLost;
        u.T_world_lidar = scan->T_world_lidar;
        u.covariance = (1.0 + params_.bias_scale) * r;
        u.rejections = params_.lost_after;
        return u;
      }
    }
  }
  u.T_world_lidar = T_world_lidar_;
  u.covariance = reported_covariance_;
  u.rejections = rejections_;
  return u;
}

}  // namespace reloc
