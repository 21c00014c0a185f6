#pragma once
// SE(3) poses, log-quaternions and the paper's pose-error metrics.
#include <Eigen/Geometry>
#include <vector>

namespace reloc {

using Pose = Eigen::Isometry3d;  // world <- lidar unless a name says otherwise

// Log-quaternion (3-vector, as in the PoseNet/LightLoc pose heads): log(q) = u * acos(w),
// with q forced to the hemisphere w >= 0 so the map is continuous.
Eigen::Vector3d quat_to_log(const Eigen::Quaterniond& q);
Eigen::Quaterniond log_to_quat(const Eigen::Vector3d& logq);

Pose make_pose(const Eigen::Quaterniond& q, const Eigen::Vector3d& t);
// Row-major 3x4 [R|t] as written in KITTI poses.txt.
Pose pose_from_kitti_row(const double row[12]);
void pose_to_kitti_row(const Pose& pose, double row[12]);
// Roll, pitch, yaw (x, y, z extrinsic; NCLT's convention) to a rotation.
Eigen::Matrix3d rotation_from_rpy(double roll, double pitch, double yaw);

// Translation error = 3D L2 distance (m).
double translation_error(const Pose& gt, const Pose& est);
// Rotation error = 2 acos(|<q_gt, q_est>|) in degrees.
double rotation_error_deg(const Pose& gt, const Pose& est);

struct ErrorSummary {
  int count = 0;
  double mean_t = 0, median_t = 0, mean_r = 0, median_r = 0;
};
// Median of a copy (even counts average the two middle values); 0 for empty input.
double median(std::vector<double> v);
ErrorSummary summarize_errors(const std::vector<double>& t_err, const std::vector<double>& r_err);
// Fraction of queries with t_err <= t_max AND r_err <= r_max; `total` counts failed queries too.
double recall_at(const std::vector<double>& t_err, const std::vector<double>& r_err, double t_max, double r_max,
                 int total = -1);

}  // namespace reloc
