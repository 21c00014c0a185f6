#include "reloc/dds/motion.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace reloc::dds {
namespace {

bool all_finite(const double* v, int n) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

// A pose and covariance from the wire's arrays, or why not.
std::string read_pose(const std::array<double, 3>& position, const std::array<double, 4>& orientation,
                      const std::array<double, 36>& covariance, const MotionLimits& limits, const char* what,
                      Eigen::Isometry3d& T, Matrix6d& cov) {
  const std::string name(what);
  if (!all_finite(position.data(), 3) || !all_finite(orientation.data(), 4) || !all_finite(covariance.data(), 36))
    return name + ": not every number is finite";
  Eigen::Quaterniond q(orientation[3], orientation[0], orientation[1], orientation[2]);
  if (std::abs(q.norm() - 1.0) > limits.quaternion_tolerance)
    return name + ": orientation is not a unit quaternion (norm " + std::to_string(q.norm()) + ")";
  q.normalize();
  T = Eigen::Isometry3d::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = Eigen::Vector3d(position[0], position[1], position[2]);
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) cov(i, j) = covariance[static_cast<std::size_t>(i * 6 + j)];
  const double scale = std::max(1e-300, cov.cwiseAbs().maxCoeff());
  if (!(cov - cov.transpose()).isZero(1e-9 * scale)) return name + ": covariance is not symmetric";
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(cov);
  if (eig.info() != Eigen::Success || !(eig.eigenvalues().minCoeff() > 0))
    return name + ": covariance is not positive definite";
  return {};
}

}  // namespace

MotionCheck motion_from_hint(const msg::MotionHint& hint, const MotionLimits& limits) {
  MotionCheck out;
  MotionInput in;
  in.request_id = hint.request_id();
  in.since_request_id = hint.since_request_id();
  if (hint.has_motion()) {
    if (hint.since_request_id() == 0) {
      out.error = "motion: given without the request it starts at (since_request_id 0)";
      return out;
    }
    if (hint.since_request_id() == hint.request_id()) {
      out.error = "motion: starts at its own request";
      return out;
    }
    OdometryStep step;
    out.error = read_pose(hint.motion_position(), hint.motion_orientation(), hint.motion_covariance(), limits, "motion",
                          step.T_prev_curr, step.covariance);
    if (!out.error.empty()) return out;
    if (step.T_prev_curr.translation().norm() > limits.max_motion_m) {
      out.error = "motion: " + std::to_string(step.T_prev_curr.translation().norm()) + " m between two scans (limit " +
                  std::to_string(limits.max_motion_m) + " m)";
      return out;
    }
    in.motion = step;
  }
  if (hint.has_initial_pose()) {
    ScanPose pose;
    out.error = read_pose(hint.initial_position(), hint.initial_orientation(), hint.initial_covariance(), limits,
                          "initial pose", pose.T_world_lidar, pose.covariance);
    if (!out.error.empty()) return out;
    if (pose.T_world_lidar.translation().cwiseAbs().maxCoeff() > limits.max_abs_coordinate) {
      out.error = "initial pose: a coordinate beyond " + std::to_string(limits.max_abs_coordinate) + " m";
      return out;
    }
    in.initial_pose = pose;
  }
  out.input = in;
  return out;
}

namespace {
void put_pose(const Eigen::Isometry3d& T, const Matrix6d& cov, std::array<double, 3>& position,
              std::array<double, 4>& orientation, std::array<double, 36>& covariance) {
  const Eigen::Quaterniond q(T.linear());
  position = {T.translation().x(), T.translation().y(), T.translation().z()};
  orientation = {q.x(), q.y(), q.z(), q.w()};
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) covariance[static_cast<std::size_t>(i * 6 + j)] = cov(i, j);
}
}  // namespace

void fill_motion_hint(uint64_t since_request_id, const std::optional<OdometryStep>& motion,
                      const std::optional<ScanPose>& initial_pose, msg::MotionHint& hint) {
  hint.since_request_id(since_request_id);
  hint.has_motion(motion.has_value());
  hint.has_initial_pose(initial_pose.has_value());
  hint.motion_orientation({0, 0, 0, 1});
  hint.initial_orientation({0, 0, 0, 1});
  if (motion)
    put_pose(motion->T_prev_curr, motion->covariance, hint.motion_position(), hint.motion_orientation(),
             hint.motion_covariance());
  if (initial_pose)
    put_pose(initial_pose->T_world_lidar, initial_pose->covariance, hint.initial_position(), hint.initial_orientation(),
             hint.initial_covariance());
}

msg::TrackStatus track_status(TrackState state) {
  switch (state) {
    case TrackState::kNone: return msg::TRACK_NONE;
    case TrackState::kGlobal: return msg::TRACK_GLOBAL;
    case TrackState::kTracking: return msg::TRACK_TRACKING;
    case TrackState::kLost: return msg::TRACK_LOST;
  }
  return msg::TRACK_NONE;
}

const char* track_status_name(msg::TrackStatus status) {
  switch (status) {
    case msg::TRACK_NONE: return "none";
    case msg::TRACK_GLOBAL: return "global";
    case msg::TRACK_TRACKING: return "tracking";
    case msg::TRACK_LOST: return "lost";
    case msg::TRACK_BAD_HINT: return "bad_hint";
  }
  return "unknown";
}

void fill_track_reply(const TrackUpdate& u, msg::TrackReply& rep) {
  rep.state(track_status(u.state));
  rep.scan_used(u.scan_used);
  rep.scan_rejected(u.scan_rejected);
  rep.relocalized(u.relocalized);
  rep.mahalanobis2(static_cast<float>(u.mahalanobis2));
  rep.rejections(static_cast<uint32_t>(std::max(0, u.rejections)));
  rep.orientation({0, 0, 0, 1});
  if (u.state != TrackState::kNone)
    put_pose(u.T_world_lidar, u.covariance, rep.position(), rep.orientation(), rep.covariance());
}

ScanPose track_reply_pose(const msg::TrackReply& rep) {
  ScanPose p;
  const auto& o = rep.orientation();
  p.T_world_lidar = Eigen::Isometry3d::Identity();
  p.T_world_lidar.linear() = Eigen::Quaterniond(o[3], o[0], o[1], o[2]).normalized().toRotationMatrix();
  p.T_world_lidar.translation() = Eigen::Vector3d(rep.position()[0], rep.position()[1], rep.position()[2]);
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) p.covariance(i, j) = rep.covariance()[static_cast<std::size_t>(i * 6 + j)];
  return p;
}

}  // namespace reloc::dds
