#pragma once
// Continuous localization for one robot (issue #16): an error-state Kalman filter on SE(3) that
// fuses each single-scan pose (the solver's) with the odometry since the previous scan.
//
// State: T_world_lidar and its 6x6 covariance over a right perturbation [w; v] in the LiDAR frame
// (R = R̂·Exp(w), t = t̂ + R̂·v), the solver's convention (solver.hpp), so its covariance plugs in.
// Odometry T_prev_curr (lidar at the previous scan <- lidar now) carries its own covariance in the
// current LiDAR frame. A scan pose whose innovation fails a chi-square test is rejected, not fused;
// after `max_rejections` rejections in a row the track is dropped (kLost) and the next scan starts
// it again from that scan alone (kGlobal), so a kidnapped robot is re-localized, not dragged along.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <string>

namespace reloc {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

// What a reply says about the pose it carries.
enum class TrackState {
  kNone,      // no pose: no track and this scan gave none
  kGlobal,    // from this scan alone: the first fix, or the track (re)started from it
  kTracking,  // fused: the track's prediction corrected by this scan, or coasting on odometry
  kLost,      // the track was dropped this scan (too many inconsistent scans); pose from the scan if any
};
const char* track_state_name(TrackState state);

struct OdometryStep {
  Eigen::Isometry3d T_prev_curr = Eigen::Isometry3d::Identity();  // lidar(prev) <- lidar(now)
  Matrix6d covariance = Matrix6d::Zero();                          // [rot; trans], current frame
};

struct ScanPose {
  Eigen::Isometry3d T_world_lidar = Eigen::Isometry3d::Identity();
  Matrix6d covariance = Matrix6d::Identity();  // the solver's Gauss-Newton estimate [rot; trans]
};

struct TrackerParams {
  // The solver's covariance counts every correspondence as independent, so it is overconfident:
  // the fused one uses scale * it, but never less than the floor below (per axis, 1 sigma).
  double measurement_scale = 25.0;
  double min_sigma_t = 0.25;        // m
  double min_sigma_r = 0.004;       // rad (0.23 deg)
  // Chi-square bound on the innovation's squared Mahalanobis distance (6 DOF): 16.81 = 99 %.
  double gate_chi2 = 16.81;
  // Rejected scans in a row after which the track is dropped.
  int max_rejections = 3;
  // Extra process noise per scan on top of the odometry's own (1 sigma): keeps the filter from
  // becoming overconfident when the odometry understates its drift.
  double process_sigma_t = 0.02;    // m
  double process_sigma_r = 0.0005;  // rad
  // Empty when valid, else the bad field.
  std::string validate() const;
};

struct TrackUpdate {
  TrackState state = TrackState::kNone;
  Eigen::Isometry3d T_world_lidar = Eigen::Isometry3d::Identity();  // valid unless kNone
  Matrix6d covariance = Matrix6d::Zero();
  bool scan_used = false;      // the scan's pose was fused or (re)started the track
  bool scan_rejected = false;  // the scan gave a pose and the gate refused it
  double mahalanobis2 = 0;     // the scan's innovation against the prediction (0 without a track)
  int rejections = 0;          // rejected scans in a row, after this update
};

class PoseTracker {
 public:
  explicit PoseTracker(const TrackerParams& params = {});  // throws std::invalid_argument

  // One scan: `odometry` is the motion since the previous update (none: the robot sends none, and
  // the tracker starts again from each scan: exactly the single-scan answer); `scan` is the
  // solver's pose (none: the scan gave no pose; the track coasts on odometry).
  TrackUpdate update(const std::optional<OdometryStep>& odometry, const std::optional<ScanPose>& scan);

  bool tracking() const { return has_track_; }
  const Eigen::Isometry3d& T_world_lidar() const { return T_world_lidar_; }
  const Matrix6d& covariance() const { return covariance_; }
  void reset() { has_track_ = false; rejections_ = 0; }

  // The covariance a scan pose enters the filter with (scale and floor applied).
  Matrix6d measurement_covariance(const Matrix6d& solver_covariance) const;

 private:
  TrackUpdate start_from(const ScanPose& scan, TrackState state);

  TrackerParams params_;
  bool has_track_ = false;
  int rejections_ = 0;
  Eigen::Isometry3d T_world_lidar_ = Eigen::Isometry3d::Identity();
  Matrix6d covariance_ = Matrix6d::Zero();
};

// Right-perturbation difference [w; v] with b = a ⊞ [w; v] (R_b = R_a Exp(w), t_b = t_a + R_a v).
Vector6d pose_difference(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b);
// a ⊞ delta.
Eigen::Isometry3d pose_plus(const Eigen::Isometry3d& a, const Vector6d& delta);
// Squared Mahalanobis distance of `estimate` from `truth` under the estimate's covariance (NEES).
double pose_nees(const Eigen::Isometry3d& truth, const Eigen::Isometry3d& estimate, const Matrix6d& covariance);

}  // namespace reloc
