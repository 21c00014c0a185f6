#pragma once
// reloc_localize --track: each test drive localized scan by scan as a robot would, the single-scan
// poses fused with the drive's odometry by a PoseTracker (issue #16), and the benchmark's kidnaps.
#include <string>
#include <utility>
#include <vector>

#include "reloc/core/pose_tracker.hpp"
#include "reloc/io/dataset.hpp"
#include "reloc/models/localizer.hpp"

namespace reloc::tools {

struct TrackedRunOptions {
  TrackerParams tracker;
  bool use_prior = true;  // the solver sees only the pairs the prediction explains
  int every = 1;  // localize every N-th scan (the odometry is composed over the skipped ones)
  // Every kidnap_every localized scans the robot is teleported kidnap_jump scans further along its
  // drive (modulo its length) while its odometry reports an ordinary step; 0 = no kidnaps.
  int kidnap_every = 0;
  int kidnap_jump = 0;  // 0 = a third of the drive
  std::string results_csv;  // tracked poses in the results format (reloc_eval); not with kidnaps
  std::string track_csv;  // per scan: state, gate, errors, NEES, filter time
  std::string summary_json;  // the benchmark's tracking figures
  // Calibration of the reported covariance: trackers with these (bias_scale, bias_length_m) run in
  // lockstep with the main one (same gain, same poses: only their covariance differs) and the
  // summary gives each one's NEES, so one pass over the drives compares them.
  std::vector<std::pair<double, double>> bias_sweep;
};

// Runs every sequence in `seqs` (ground truth from their poses) and writes what the options name.
// Throws std::runtime_error when a sequence has no odometry.txt.
void run_tracked(const Localizer& localizer, const SceneInfo& scene, const std::vector<const Sequence*>& seqs,
                 const TrackedRunOptions& options);

}  // namespace reloc::tools
