#pragma once
// Per-correspondence records of a localization run, for the per-class analysis (paper Table 4).
// Written by an in-process evaluation (one block of rows per scan), read by `reloc_eval`.
// CSV header line:
//   sequence,index,cell_x,cell_y,cell_z,pred_x,pred_y,pred_z,inlier
// cell_* = the stride-8 cell's mean LiDAR-frame point (the correspondence's source point), pred_* =
// the regressed world point in the dataset's world frame (the frame of poses.txt, i.e. with any
// training-mean centring undone), inlier = 1 when the solver's final pose kept it, else 0.
#include <Eigen/Core>
#include <fstream>
#include <string>
#include <vector>

namespace reloc::eval {

struct CorrespondenceRecord {
  std::string sequence;
  int index = 0;  // scan index in the sequence
  Eigen::Vector3d cell = Eigen::Vector3d::Zero();
  Eigen::Vector3d pred = Eigen::Vector3d::Zero();
  bool inlier = false;
};

inline constexpr const char* kCorrespondenceCsvHeader =
    "sequence,index,cell_x,cell_y,cell_z,pred_x,pred_y,pred_z,inlier";

// Streaming writer: writes the header when the file is new or empty (or always when !append).
// Throws std::runtime_error naming the file on IO errors, std::invalid_argument for a sequence name
// with a comma/newline or a non-finite coordinate.
class CorrespondenceCsvWriter {
 public:
  explicit CorrespondenceCsvWriter(const std::string& path, bool append = false);
  void write(const CorrespondenceRecord& r);
  void write(const std::vector<CorrespondenceRecord>& rs);
  void flush();
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::ofstream out_;
};

void write_correspondences_csv(const std::string& path, const std::vector<CorrespondenceRecord>& rs);
// Throws reloc::IoError naming file:line on a bad header, wrong column count or bad number.
std::vector<CorrespondenceRecord> read_correspondences_csv(const std::string& path);

}  // namespace reloc::eval
