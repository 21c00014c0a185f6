#pragma once
// The localization results CSV written by `reloc_client replay` and in-process runs, read by
// `reloc_eval`. Header line:
//   sequence,index,timestamp,status,x,y,z,qx,qy,qz,qw,inliers,correspondences,inlier_ratio,latency_ms
// status is the reply status name ("ok", "low_confidence", "bad_input", "timeout", ...); the pose
// columns are world <- lidar and are NaN when there is no pose.
#include <Eigen/Geometry>
#include <limits>
#include <string>
#include <vector>

namespace reloc {

struct ResultRow {
  std::string sequence;
  int index = 0;  // scan index in the sequence
  double timestamp = 0;
  std::string status;
  Eigen::Vector3d t = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Quaterniond q = Eigen::Quaterniond(std::numeric_limits<double>::quiet_NaN(), 0, 0, 0);
  int inliers = 0;
  int correspondences = 0;
  double inlier_ratio = 0;
  double latency_ms = 0;
  bool has_pose() const { return t.allFinite() && q.coeffs().allFinite(); }
};

void write_results_csv(const std::string& path, const std::vector<ResultRow>& rows);
// Appends one row; writes the header first when the file is new/empty (used while replaying so
// an interrupted replay keeps every row already answered).
void append_result_row(const std::string& path, const ResultRow& row);
std::vector<ResultRow> read_results_csv(const std::string& path);  // throws IoError file:line

}  // namespace reloc
